"""How a run's video is rendered: its settings, its size, the control steps it shows."""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import numpy as np

from knee_testbed.errors import InvalidInputError

DEFAULT_FPS = 25.0
"""Video frame rate: 25 fps divides the 1 kHz control rate (a frame every 40 steps)."""


@dataclasses.dataclass(frozen=True)
class VideoSettings:
    """How a run's video is rendered and encoded (validated; sizes are made even).

    All three costly options are off by default: in software GL they cost about 2.5-3x
    (``multisample``), 5-7x (``shadows``) and 2x (``skybox``) the frame time (module
    docstring of ``knee_testbed.video``).

    Parameters
    ----------
    fps : float
        Frame rate, frames per second, in [1, 240].
    width, height : int
        Frame size, px, in [32, 4096]; an odd size is made even (H.264 4:2:0).
    multisample : int
        MSAA samples: 0 (off), 2, 4, 8 or 16.
    shadows : bool
        The scene's shadow maps.
    skybox : bool
        The gradient background.
    inset : bool
        The ``coupling`` camera's close-up at the top right, with the gap gauge.
    ghost : bool
        The translucent shank turned to the reference angle.
    crf : int
        H.264 constant rate factor, in [0, 51] (lower: better, larger).
    preset : str
        x264 preset: ``ultrafast``, ``superfast``, ``veryfast``, ``faster``, ``fast``,
        ``medium`` or ``slow``.
    display_scale : float
        The scale the frames are shown at, in [0.1, 1] (below 1: a panel of a comparison
        grid, ``grid.panel_settings``): the text and the gap gauge are drawn large enough
        to read there, and only the main labels.

    Raises
    ------
    InvalidInputError
        If a setting is out of its range or of the wrong type (naming the setting).
    """

    fps: float = DEFAULT_FPS
    width: int = 640
    height: int = 480
    multisample: int = 0
    shadows: bool = False
    skybox: bool = False
    inset: bool = True
    ghost: bool = True
    crf: int = 23
    preset: str = "veryfast"
    display_scale: float = 1.0

    def __post_init__(self) -> None:
        if not (
            isinstance(self.fps, (int, float)) and math.isfinite(self.fps) and 1 <= self.fps <= 240
        ):
            raise InvalidInputError(f"must be in [1, 240], got {self.fps!r}", argument="fps")
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise InvalidInputError(
                    f"expected a whole number of pixels, got {value!r}", argument=name
                )
            if not 32 <= value <= 4096:
                raise InvalidInputError(
                    f"must be in [32, 4096] pixels, got {value!r}", argument=name
                )
            # H.264 with 4:2:0 chroma needs even frame sizes.
            object.__setattr__(self, name, int(value) - int(value) % 2)
        scale = self.display_scale
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and 0.1 <= scale <= 1):
            raise InvalidInputError(f"must be in [0.1, 1], got {scale!r}", argument="display_scale")
        if self.multisample not in (0, 2, 4, 8, 16):
            raise InvalidInputError(
                f"choose 0, 2, 4, 8 or 16, got {self.multisample!r}", argument="multisample"
            )
        if not 0 <= self.crf <= 51:
            raise InvalidInputError(f"must be in [0, 51], got {self.crf!r}", argument="crf")
        presets = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow")
        if self.preset not in presets:
            raise InvalidInputError(
                f"choose one of {', '.join(presets)}, got {self.preset!r}", argument="preset"
            )

    def to_dict(self) -> dict[str, Any]:
        """The settings as a dict, for a run's config.json.

        Returns
        -------
        dict
            Field name to value.
        """
        return dataclasses.asdict(self)


def parse_size(size: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480).

    Parameters
    ----------
    size : str
        ``WIDTHxHEIGHT`` in decimal digits, ``x`` or ``X`` between them; spaces around
        are allowed.

    Returns
    -------
    tuple of (int, int)
        ``(width, height)``, px (not checked for range here).

    Raises
    ------
    InvalidInputError
        On anything else (``argument="size"``).
    """
    match = re.fullmatch(r"\s*([0-9]+)\s*[xX]\s*([0-9]+)\s*", size)
    if match is None:  # [0-9], not \d: int() refuses other scripts' digits, such as "²"
        raise InvalidInputError(
            f"expected WIDTHxHEIGHT such as 640x480, got {size!r}", argument="size"
        )
    return int(match[1]), int(match[2])


def frame_steps(duration: float, control_period: float, fps: float) -> np.ndarray:
    """Control-step indices at which the frames are taken: round(duration x fps) frames.

    Frame j shows the state at the control step nearest to j / fps.

    Parameters
    ----------
    duration : float
        The run's length, s.
    control_period : float
        The control step, s.
    fps : float
        The video's frame rate, frames per second.

    Returns
    -------
    numpy.ndarray of int64
        One control-step index per frame, non-decreasing, at most the last step.
    """
    n_frames = int(round(duration * fps))
    n_steps = int(round(duration / control_period))
    steps = np.rint(np.arange(n_frames) / fps / control_period).astype(np.int64)
    return np.minimum(steps, max(n_steps - 1, 0))
