"""Backlash control laws: one module per law, a registry, and ``make(name, **gains)``."""

from __future__ import annotations

from typing import Any

from controllers.adaptive import SuAdaptive
from controllers.base import Controller, Gain, validate_gains
from controllers.df_compensator import DFCompensator
from controllers.inverse import AdaptiveBacklashInverse, BacklashInverse
from controllers.neural import NeuralBacklash
from controllers.optimal import OptimalGapTraversal
from controllers.optimal_identified import OptimalIdentified
from controllers.pid import PID, PIDLaw
from controllers.robust import RobustVSC
from controllers.zero import ZeroCommand
from knee_testbed.errors import InvalidInputError
from knee_testbed.params import KneeParams

REGISTRY: dict[str, type[Controller]] = {
    PID.name: PID,
    RobustVSC.name: RobustVSC,
    SuAdaptive.name: SuAdaptive,
    BacklashInverse.name: BacklashInverse,
    AdaptiveBacklashInverse.name: AdaptiveBacklashInverse,
    DFCompensator.name: DFCompensator,
    NeuralBacklash.name: NeuralBacklash,
    OptimalGapTraversal.name: OptimalGapTraversal,
    OptimalIdentified.name: OptimalIdentified,
    ZeroCommand.name: ZeroCommand,
}
"""Controller name -> class. Every law registers here."""


def make(name: str, params: KneeParams | None = None, **gains: Any) -> Controller:
    """A controller by registry name, with nominal model parameters and gain overrides."""
    if name not in REGISTRY:
        raise InvalidInputError(
            f"unknown controller {name!r}; choose one of {', '.join(REGISTRY)}",
            argument="controller",
        )
    return REGISTRY[name](params, **gains)


__all__ = ["REGISTRY", "Controller", "Gain", "PID", "PIDLaw", "make", "validate_gains"]
