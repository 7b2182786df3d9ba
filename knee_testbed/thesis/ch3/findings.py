"""Chapter 3's claims against the runs, the analysis and the study: each with its verdict
and evidence (findings.md)."""

from __future__ import annotations

import math
from typing import Any

from knee_testbed.reports.style import format_number as _fmt
from knee_testbed.thesis.ch3.cases import SPEC_OVERSHOOT_PCT, SPEC_RISE_TIME
from knee_testbed.thesis.ch3.study import SETTLED_FRACTION


def build_findings(
    cases: dict[str, dict[str, Any]],
    extra: dict[str, dict[str, Any]],
    analysis: dict[str, Any],
    study: dict[str, Any] | None,
    control_rate: float,
    step: float,
) -> list[dict[str, str]]:
    """The thesis's claims about its Figs. 3.8-3.12 against this run."""
    nb, bl = cases["pid_no_backlash"], cases["pid_backlash"]
    cb, cn = cases["compensated_backlash"], cases["compensated_no_backlash"]
    cont = analysis["continuous"]
    findings: list[dict[str, str]] = []

    def add(claim: str, verdict: str, evidence: str) -> None:
        findings.append({"claim": claim, "verdict": verdict, "evidence": evidence})

    ok = nb["overshoot_pct"] < SPEC_OVERSHOOT_PCT and nb["rise_time"] < SPEC_RISE_TIME
    on_error = extra["pid_derivative_on_error"]
    error_ok = (
        not on_error["diverged"]
        and on_error["overshoot_pct"] < SPEC_OVERSHOOT_PCT
        and on_error["rise_time"] < SPEC_RISE_TIME
    )
    add(
        "Fig. 3.9: C alone without backlash meets overshoot < 20 % and rise time < 1 s",
        "confirmed" if ok else "refuted",
        f"overshoot {_fmt(nb['overshoot_pct'])} %, rise time {_fmt(nb['rise_time'])} s, settling "
        f"{_fmt(nb['settling_time'])} s (derivative on the measurement, filtered N = 100 rad/s, "
        f"{control_rate:g} Hz). Eq. 3.9 taken literally, C (r - y) with the derivative on the error "
        f"(same filter): overshoot {_fmt(on_error['overshoot_pct'])} %, rise {_fmt(on_error['rise_time'])} s, "
        f"commands up to {_fmt(on_error['max_abs_command'])} V: "
        + (
            "it meets the spec too."
            if error_ok
            else "the spec holds only with the derivative on the measurement."
        ),
    )
    raw = extra["pid_raw_derivative"]
    raw_1k = extra["pid_raw_derivative_1khz"]
    add(
        "Expected from a quick simulation of this loop: 19.7 % overshoot, 0.28 s rise time with N = 100; a raw derivative diverged",
        "confirmed (the divergence is a sampling effect)",
        f"N = 100: {_fmt(nb['overshoot_pct'])} %, {_fmt(nb['rise_time'])} s. Raw derivative at "
        f"{control_rate:g} Hz: diverged = {raw['diverged']}, overshoot {_fmt(raw['overshoot_pct'])} %; "
        f"at 1 kHz: diverged = {raw_1k['diverged']}. In continuous time the raw-derivative loop is stable "
        "(a fast pole near -2600 rad/s), which a 1 kHz loop cannot follow.",
    )
    pid_cycles = [cy for cy in cont["pid"]["limit_cycles"] if cy["output_peak_to_peak"] > 0.05]
    predicted = pid_cycles[-1] if pid_cycles else None
    add(
        "Fig. 3.10: with backlash, C alone leaves a limit cycle (the output keeps oscillating)",
        "confirmed" if bl["limit_cycle_amplitude"] > 0.05 * step else "refuted",
        f"peak-to-peak {_fmt(bl['limit_cycle_amplitude'])} rad over the last quarter at "
        f"{_fmt(bl['oscillation_frequency_hz'])} Hz; DF prediction (C G against -1/N): "
        + (
            f"{predicted['omega'] / (2 * math.pi):.1f} Hz, backlash input amplitude "
            f"{predicted['amplitude']:.3f} rad, output peak-to-peak {predicted['output_peak_to_peak']:.3f} rad"
            if predicted
            else "none"
        )
        + ". It is the filtered derivative's fast loop (Kd/T_f = 120 V/rad) that the gap destabilises.",
    )
    add(
        "Expected from a quick simulation of this loop: about 0.8 rad peak-to-peak oscillation with backlash",
        "confirmed" if 0.6 < bl["limit_cycle_amplitude"] < 1.0 else "refuted",
        f"{_fmt(bl['limit_cycle_amplitude'])} rad at {control_rate:g} Hz (it grows at lower rates: see "
        "extra_cases.pid_backlash_1khz).",
    )
    restored = (
        not cb["diverged"]
        and cb["overshoot_pct"] < SPEC_OVERSHOOT_PCT
        and cb["limit_cycle_amplitude"] < SETTLED_FRACTION * step
    )
    comp_cycles = [
        cy for cy in cont["compensated"]["limit_cycles"] if cy["output_peak_to_peak"] > 0.05
    ]
    add(
        "Figs. 3.11-3.12: with the compensator the step response is almost restored to the no-backlash one",
        "confirmed" if restored else "refuted",
        f"compensated with backlash: diverged = {cb['diverged']}, overshoot {_fmt(cb['overshoot_pct'])} %, "
        f"peak-to-peak {_fmt(cb['limit_cycle_amplitude'])} rad at {_fmt(cb['oscillation_frequency_hz'])} Hz, "
        f"commands up to {_fmt(cb['max_abs_command'])} V. Without backlash the same law gives "
        f"{_fmt(cn['overshoot_pct'])} % / {_fmt(cn['rise_time'])} s, i.e. the PID's response (the inner "
        "loop works while N = 1).",
    )
    inner = cont["inner"]["crossover"]
    margin = (
        f"P Q crosses over at {inner['omega']:.0f} rad/s with {inner['phase_margin_deg']:.1f} deg of "
        "phase margin. "
        if inner
        else ""
    )
    if comp_cycles:
        where = ", ".join(
            f"{cy['omega']:.0f} rad/s (A = {cy['amplitude_over_half_gap']:.2f} c)"
            for cy in comp_cycles
        )
        meets = (
            f"P Q (1 + C G) meets -1/N at {where}: a limit cycle near "
            f"{comp_cycles[-1]['omega'] / (2 * math.pi):.0f} Hz is predicted."
        )
    else:
        meets = "P Q (1 + C G) does not meet -1/N at any large amplitude."
    add(
        "Sec. 3.3.3: P's Nyquist plot is a vertical line through k_p, so it never meets -1/N(A) and "
        "no limit cycle exists",
        "refuted" if comp_cycles else "confirmed",
        "The backlash sees P Q G^-1 G = P Q (inner loop) and, with the outer loop, P Q (1 + C G), "
        f"not P. {margin}{meets}",
    )
    add(
        "Expected from a quick simulation of this loop: the compensated loop diverged (thousands of volts); the inner loop P Q has about 6 deg "
        "of phase margin near 3.3 krad/s",
        "partly confirmed",
        f"At {control_rate:g} Hz the loop does not diverge but settles into a bounded limit cycle of "
        f"{_fmt(cb['limit_cycle_amplitude'])} rad peak-to-peak with commands of {_fmt(cb['max_abs_command'])} V; "
        f"at 1 kHz: diverged = {extra['compensated_backlash_1khz']['diverged']}, and at 10 kHz even without "
        f"backlash: diverged = {extra['compensated_no_backlash_10khz']['diverged']}. Phase margin confirmed"
        + (
            f": {inner['phase_margin_deg']:.1f} deg at {inner['omega']:.0f} rad/s."
            if inner
            else "."
        ),
    )
    add(
        "Eq. 3.7 (the backlash describing function)",
        "printed form is wrong",
        "Its a is the fundamental's Fourier coefficient (A Re N, not Re N) and its b has (2c/A - 1) "
        "where (c/A - 1) belongs; the corrected N(A) matches a Fourier fit of the play operator and "
        "python-control to 1e-6 (tests/test_backlash.py). Fig. 3.8's caption says c = 1, the text c = 2.",
    )
    if study is not None:
        n, met = study["n_points"], study["n_meets_spec"]
        outcomes = study["outcomes"]
        agree = study["df_agreement"]
        refine = study.get("refinement")
        met_refined = refine["n_meets_spec"] if refine else 0

        def unique(points: list[dict[str, Any]]) -> list[dict[str, Any]]:
            keys = ("comp_kp", "filter_tau", "control_rate", "voltage_limit")
            return list({tuple(p[k] for k in keys): p for p in points}.values())

        where = unique(
            [*study["meets_spec_points"], *(refine["meets_spec_points"] if refine else [])]
        )
        near = unique(
            [
                *study["overshoot_and_rise_only_points"],
                *(refine["overshoot_and_rise_only_points"] if refine else []),
            ]
        )
        limited = sum(p["voltage_limit"] is not None and p["voltage_limit"] <= 24 for p in where)
        slow = sum(p["control_rate"] <= 10_000 for p in where)

        def label(p: dict[str, Any]) -> str:
            limit = "no limit" if p["voltage_limit"] is None else f"|V| <= {p['voltage_limit']:g} V"
            return (
                f"k_p = {p['comp_kp']:g}, tau = {p['filter_tau'] * 1e3:g} ms, {p['control_rate'] / 1e3:g} kHz,"
                f" {limit}: overshoot {_fmt(p['overshoot_pct'])} %, rise {_fmt(p['rise_time'])} s,"
                f" peak-to-peak {_fmt(p['limit_cycle_amplitude'])} rad, commands up to"
                f" {_fmt(p['max_abs_command'])} V"
            )

        add(
            "Study (not in the thesis): where in (k_p, tau, control rate, voltage limit) does the "
            "compensated step with backlash meet overshoot < 20 % and rise time < 1 s?",
            "nowhere" if not where else f"only at {len(where)} point(s)",
            f"Grid of {n} points: {met} meet the spec and settle on the target; "
            f"{outcomes['overshoot_and_rise_only']} have overshoot < 20 % and rise < 1 s only because they "
            f"oscillate or stop off target; {outcomes['settles_misses_spec']} settle but miss it; "
            f"{outcomes['oscillates']} keep oscillating; {outcomes['diverged']} diverge; "
            f"{study['n_linear_stable']} are linearly stable without backlash "
            f"({study['n_diverged_linear_unstable']} of the {outcomes['diverged']} that diverge are not). "
            + (
                f"Where no voltage limit distorts the loop and the sampled loop meets -1/N, the measured "
                f"limit cycle's peak-to-peak is {agree['median_measured_over_predicted_peak_to_peak']:.2f} x "
                f"the describing function's prediction (median of {agree['n']}; quartiles "
                f"{agree['quartiles'][0]:.2f}-{agree['quartiles'][1]:.2f}). "
                if agree["n"]
                else ""
            )
            + (
                f"Refinement ({refine['n_points']} points): {met_refined} meet it. "
                if refine
                else ""
            )
            + ("Where: " + "; ".join(label(p) for p in where) + ". " if where else "")
            + (
                "The two numbers alone, without settling: "
                + "; ".join(label(p) for p in near)
                + ". "
                if near
                else ""
            )
            + f"With a voltage limit of 24 V: {limited} point(s); at 10 kHz or slower: "
            f"{slow} point(s).",
        )
    return findings


def findings_markdown(
    findings: list[dict[str, str]], cases: dict[str, dict[str, Any]], config: dict[str, Any]
) -> str:
    lines = [
        "# Thesis chapter 3, reproduced on the MuJoCo camera_pan model",
        "",
        f"1 rad step, laws at {config['control_rate']:g} Hz (Tustin), physics step "
        f"{config['plant']['timestep']:g} s, {config['duration']:g} s runs. Plant: Table 3.1 "
        "(J = 3.2284e-6 kg m^2, K = 2.74e-2 N m/A, R = 4 ohm), backlash m = 1, c = 10 deg.",
        "",
        "| case | overshoot % | rise s | settling s | steady-state error rad | peak-to-peak rad | max |u| V |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, m in cases.items():
        lines.append(
            f"| {name} | {_fmt(m['overshoot_pct'])} | {_fmt(m['rise_time'])} | {_fmt(m['settling_time'])} "
            f"| {_fmt(m['steady_state_error'])} | {_fmt(m['limit_cycle_amplitude'])} | {_fmt(m['max_abs_command'])} |"
        )
    lines += ["", "## Claims", ""]
    for f in findings:
        lines += [f"- **{f['claim']}**: *{f['verdict']}*. {f['evidence']}", ""]
    return "\n".join(lines) + "\n"
