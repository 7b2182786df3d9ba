"""Findings on tracking: robust against adaptive (sec. 4.4.3-4.4.4), the neural law's jitter
(sec. 4.4.5)."""

from __future__ import annotations

import math

from knee_testbed.plant.chain import nominal_damping
from knee_testbed.reports.style import format_number as _fmt
from knee_testbed.studies.thesis.ch4.criteria import (
    ACCEPTABLE_RMS_DEG,
    JITTER_MOTOR_DEG,
    JITTER_RATIO,
    TRACKING_FAILURE,
    OutcomeView,
    format_or_diverged,
    jitters,
    nominal_params,
)
from knee_testbed.studies.thesis.ch4.signals import FAST_FACTOR, OSCILLATION_CUTOFF_HZ
from knee_testbed.studies.thesis.ch4.table import format_count
from knee_testbed.studies.thesis.verdicts import verdict_of


def finding_robust_vs_adaptive(v: OutcomeView) -> dict[str, str]:
    """Sec. 4.4.2 and 4.5: robust beats adaptive in error and in control effort.

    Parameters
    ----------
    v : OutcomeView
        The outcomes of the chapter's runs.

    Returns
    -------
    dict of str to str
        The finding: ``id``, ``claim``, ``criterion``, ``measured``, ``verdict`` and
        ``mechanism``.
    """
    wins, lines = 0, []
    for fidelity in ("full", "sandwiched"):
        r, a = f"robust/{fidelity}", f"adaptive/{fidelity}"
        r_rms, a_rms = v.rms_deg(r), v.rms_deg(a)
        r_u = math.inf if v.diverged(r) else v.metric(r, "mean_abs_u")
        a_u = math.inf if v.diverged(a) else v.metric(a, "mean_abs_u")
        e_win, u_win = r_rms < a_rms, r_u < a_u
        wins += int(e_win) + int(u_win)
        lines.append(
            f"`{fidelity}`: rms robust {format_or_diverged(r_rms)} vs adaptive {format_or_diverged(a_rms)} deg "
            f"({'robust' if e_win else 'adaptive'} better); mean |u| robust {format_or_diverged(r_u)} vs adaptive "
            f"{format_or_diverged(a_u)} V ({'robust' if u_win else 'adaptive'} lower); gap crossings robust "
            f"{format_count(v.metric(r, 'gap_crossings'))}, adaptive {format_count(v.metric(a, 'gap_crossings'))}; "
            "share of the run with an oscillating command robust "
            f"{_fmt(v.signal(r, 'u_osc_time_share'))}, adaptive {_fmt(v.signal(a, 'u_osc_time_share'))}"
        )
    mechanism = []
    if wins < 4:
        chatter = [
            fidelity
            for fidelity in ("full", "sandwiched")
            if v.signal(f"robust/{fidelity}", "u_osc_time_share")
            > v.signal(f"adaptive/{fidelity}", "u_osc_time_share")
        ]
        if chatter:
            mechanism.append(
                f"On {' and '.join(f'`{x}`' for x in chatter)} the robust command oscillates over "
                "more of the run than the adaptive one. The reconstructed robust law (controllers/"
                "robust.py) treats the backlash as a dead band of the command: it jumps between the "
                "branch offsets c_r + rho_cr = 0.21 V and c_l - rho_cl = -0.45 V (Table 4.4, read as "
                "volts) plus K/(m|r|) whenever S = e' + lambda e changes sign (smoothed only within "
                "its boundary layer). On the knee the gap is in position, not in volts, so each jump "
                "sends the motor back across the 26 deg gap: the motor rattles, the shank is pushed "
                "both ways, and near the hanging position, where gravity barely preloads either gap "
                "end, the knee stalls (Fig. 4.15); on `full` the knee falls short of the reference "
                f"by up to {format_or_diverged(v.max_deg('robust/full'))} deg (Fig. 4.13). That costs both error "
                "and effort. The adaptive law's output is continuous in S (k_d S + k* sat(S/eps) around its plant "
                "inversion), so it crosses the gap once per gravity reversal and rattles only for a "
                "while after it (Fig. 4.16)."
            )
        mechanism.append(
            "The thesis's ranking came from the real joint and its own simulation; its offsets "
            "c_r, c_l and the unit they act in are not recoverable from the text, and the ranking "
            "here is that of the reconstructions."
        )
    return {
        "id": "robust_vs_adaptive",
        "claim": "Robust control beats adaptive control in tracking error and in control effort "
        "(sec. 4.4.2, 4.5)",
        "criterion": (
            "Four comparisons, on `full` and on `sandwiched`: robust's rms_error < adaptive's and "
            "robust's mean_abs_u < adaptive's (a diverged run loses). Reproduced: 4 of 4; partly: "
            "1-3; not reproduced: 0."
        ),
        "measured": f"{wins} of 4 comparisons favour robust. " + "; ".join(lines) + ".",
        "verdict": verdict_of(wins, 4),
        "mechanism": " ".join(mechanism) or "As the thesis says.",
    }


_NEURAL_CLAIM = (
    "The neural-network controller only makes the motor jitter: its command changes "
    "faster than the motor (T = 0.2 s) can follow (sec. 4.4.1)"
)

_NEURAL_CRITERION = (
    f"Jitter: on `full` the motor angle's RMS above {OSCILLATION_CUTOFF_HZ:g} Hz is at least "
    f"{JITTER_MOTOR_DEG:g} deg and at least {JITTER_RATIO:g}x the knee's (the motor moves, "
    f"the shank does not follow). Failure: the run diverges, or its rms error is at least "
    f"{TRACKING_FAILURE:g}x PID's or above {ACCEPTABLE_RMS_DEG:g} deg. Reproduced: jitter "
    "and failure; partly: one; not reproduced: neither. The command's roughness (du RMS, "
    "reversals, fast share) is reported against PID's."
)


def finding_neural_jitter(v: OutcomeView) -> dict[str, str]:
    """Sec. 4.4.1: the neural controller only made the motor jitter.

    Parameters
    ----------
    v : OutcomeView
        The outcomes of the chapter's runs.

    Returns
    -------
    dict of str to str
        The finding: ``id``, ``claim``, ``criterion``, ``measured``, ``verdict`` and
        ``mechanism``.
    """

    n, p = "neural/full", "pid/full"
    jitter = jitters(v, n)
    fails = v.diverged(n) or (
        v.rms_deg(n) >= TRACKING_FAILURE * v.rms_deg(p) or v.rms_deg(n) >= ACCEPTABLE_RMS_DEG
    )
    params = nominal_params()
    corner = 1.0 / (2 * math.pi * params.motor_time_constant)
    others = [f for f in ("ideal", "sandwiched") if v.has(f"neural/{f}")]
    mechanism = _neural_mechanism(v, jitter, others, corner)
    if not jitter:
        mechanism.append(
            "The motor does not oscillate much more than the knee: no jitter in this sense on "
            "the simulated joint."
        )
    if not fails:
        mechanism.append("The neural law tracks acceptably on `full`, unlike on the real robot.")
    return {
        "id": "neural_jitter",
        "claim": _NEURAL_CLAIM,
        "criterion": _NEURAL_CRITERION,
        "measured": _neural_measured(v, others, corner),
        "verdict": verdict_of(int(jitter) + int(fails), 2),
        "mechanism": " ".join(mechanism) or "As the thesis says.",
    }


def _neural_measured(v: OutcomeView, others: list[str], corner: float) -> str:
    """The neural and PID runs' command roughness and motion, and neural's exact-sensor runs."""
    n, p = "neural/full", "pid/full"

    def command(key: str) -> str:
        return (
            f"du RMS {_fmt(v.signal(key, 'du_rms'))} V per sample, reversals "
            f"{_fmt(v.signal(key, 'du_sign_change_fraction'))} of consecutive changes, "
            f"{_fmt(100 * v.signal(key, 'u_fast_share'))} % of its variance above "
            f"{FAST_FACTOR * corner:.1f} Hz, spectral peak {_fmt(v.signal(key, 'u_peak_hz'))} Hz"
        )

    def motion(key: str) -> str:
        return (
            f"motor {_fmt(v.signal(key, 'motor_osc_rms_deg'))} deg vs knee "
            f"{_fmt(v.signal(key, 'knee_osc_rms_deg'))} deg RMS above {OSCILLATION_CUTOFF_HZ:g} Hz"
        )

    return (
        f"Neural on `full`: command {command(n)}; {motion(n)}; {v.summary(n)}. PID on `full`: "
        f"command {command(p)}; {motion(p)}; {v.summary(p)}. Neural with exact sensors: "
        + "; ".join(
            f"`{f}` {motion(f'neural/{f}')}, rms {format_or_diverged(v.rms_deg(f'neural/{f}'))} deg"
            for f in others
        )
        + "."
    )


def _neural_mechanism(v: OutcomeView, jitter: bool, others: list[str], corner: float) -> list[str]:
    """Why the neural law's motor jitters: its cycle against the corners, the exact-sensor
    runs, PID's own rattle (empty when the spectral peak is not finite)."""
    n, p = "neural/full", "pid/full"
    params = nominal_params()
    free_corner = nominal_damping(params) / params.motor_armature / (2 * math.pi)
    peak = v.signal(n, "u_peak_hz")
    if not (jitter and math.isfinite(peak)):
        return []
    mechanism = [
        f"The command cycles at {peak:.1f} Hz, {peak / corner:.0f}x the corner "
        f"1/(2 pi T) = {corner:.2f} Hz of motor plus leg (T = {params.motor_time_constant:g} s) "
        f"and {peak / free_corner:.1f}x that of the motor alone ({free_corner:.1f} Hz, its "
        "reflected rotor inertia against the same damping): the leg cannot follow, the unloaded "
        "motor does and swings back and forth inside the gap. This is the thesis's 'limited "
        "response time', in the sense that the loaded motor is too slow for the command."
    ]
    exact = [f for f in others if jitters(v, f"neural/{f}")]
    if exact:
        mechanism.append(
            f"The cycle also appears with exact sensors ({', '.join(f'`{f}`' for f in exact)}), "
            "so encoder quantisation is not its cause: it is the dynamic inversion's own loop "
            "through the gap (controllers/neural.py: while the motor crosses, the torque "
            "estimate stays near 0 and u winds up at the K_b + K_z3 Z_m = 50 1/s gain; the "
            "impact's spike in the estimate reverses u and sends the motor back)."
        )
    if jitters(v, p):
        mechanism.append(
            "PID makes this model's motor rattle too (see the PID finding), unlike on the "
            "thesis's joint."
        )
    return mechanism
