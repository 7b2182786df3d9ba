"""Chapter 4's findings, all of them, with the anomalies of the runs, as findings.md."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import controllers
from knee_testbed.plant.mechanisms import mechanism_of
from knee_testbed.studies.thesis.ch4.criteria import WORKS, OutcomeView, nominal_params
from knee_testbed.studies.thesis.ch4.findings_gap import (
    finding_gap_identification,
    finding_optimal,
    finding_zero_crossing_oscillation,
)
from knee_testbed.studies.thesis.ch4.findings_loosening import (
    finding_first_half_gap,
    finding_oscillation_loosening,
    finding_pid_tracks,
)
from knee_testbed.studies.thesis.ch4.findings_tracking import (
    finding_neural_jitter,
    finding_robust_vs_adaptive,
)
from knee_testbed.studies.thesis.ch4.runs import (
    OPTIMAL_FIDELITY,
    SEED,
    TASK,
    coupling_friction,
    gap_gain_name,
)
from knee_testbed.studies.thesis.ch4.table import format_degrees, table_markdown


def build_findings(outcomes: dict[str, dict[str, Any]]) -> list[dict[str, str]]:
    """The thesis's conclusions, each with its criterion, numbers, verdict and mechanism.

    Findings whose laws are not registered are left out.

    Parameters
    ----------
    outcomes : dict of str to dict
        The runs' outcomes, by key.

    Returns
    -------
    list of dict of str to str
        The findings (``id``, ``claim``, ``criterion``, ``measured``, ``verdict``,
        ``mechanism``).
    """

    v = OutcomeView(outcomes)
    findings = []
    if "pid" in controllers.REGISTRY:
        findings.append(finding_pid_tracks(v, round(coupling_friction(), 2)))
    if {"robust", "adaptive"} <= set(controllers.REGISTRY):
        findings.append(finding_oscillation_loosening(v))
        findings.append(finding_first_half_gap(v))
        findings.append(finding_robust_vs_adaptive(v))
        findings.append(finding_zero_crossing_oscillation(v))
    if {"neural", "pid"} <= set(controllers.REGISTRY):
        findings.append(finding_neural_jitter(v))
    if gap_gain_name() is not None:
        findings.append(finding_optimal(v))
        if "optimal_identified" in controllers.REGISTRY:
            findings.append(finding_gap_identification(v))
    return findings


def anomalies(outcomes: dict[str, dict[str, Any]]) -> list[tuple[str, str]]:
    """The runs that diverged, failed, or saturated at least 90 % of the time.

    Parameters
    ----------
    outcomes : dict of str to dict
        The runs' outcomes, by key.

    Returns
    -------
    list of tuple of str
        ``(key, note)`` for each, the note in Markdown.
    """
    notes = []
    for key, o in outcomes.items():
        m = o.get("metrics") or {}
        if o["error"]:
            notes.append((key, f"`{key}` raised {o['error']}"))
        elif m.get("diverged"):
            notes.append(
                (
                    key,
                    f"`{key}` diverged at t = {m['diverged_at']:.2f} s ({m.get('divergence')})",
                )
            )
        elif (m.get("saturation_fraction") or 0.0) >= 0.9:
            notes.append(
                (
                    key,
                    f"`{key}` saturated {100 * m['saturation_fraction']:.1f} % of the time "
                    f"(rms {format_degrees(m['rms_error'])} deg)",
                )
            )
    return notes


LAW_NOTES: dict[str, str] = {
    "df_compensator": "a chapter-3 law, never run on the knee by the thesis: its published P and Q "
    "cross over near 3.3 krad/s, beyond the 3.1 krad/s Nyquist frequency of 1 kHz, and G^-1 of "
    "the slow knee motor asks for volts it does not have (its docstring)",
    "inverse": "not in the thesis's experiment; its classical branch rule (branch_by_load = 0, "
    "the default) puts the motor on the wrong side of the gap while gravity swings the shank "
    "towards hanging (its docstring); the run with branch_by_load = 1 below tests that remedy",
    "inverse_adaptive": "the adaptive variant of `inverse`, with the same branch rule",
    "neural": "the dynamic inversion's cycle through the gap (its docstring; the jitter finding)",
    "robust": "its command jumps across the dead band it assumes whenever S changes sign (the "
    "robust-vs-adaptive finding)",
}
"""Where a law's own docstring (or a finding) explains a failure; cited, not measured."""


def _law(key: str) -> str:
    return key.split("/")[0]


def movement_markdown(
    findings: Sequence[dict[str, str]], shares: dict[str, Any] | None
) -> list[str]:
    """findings.md's section on how each verdict moves across the mechanisms and starts.

    Parameters
    ----------
    findings : Sequence of dict
        The chapter's findings (``id``, ``verdict``).
    shares : dict or None
        A mechanisms study's shares (``mechanisms_shares.shares``: ``by_start``), or None.

    Returns
    -------
    list of str
        The section's lines: per finding its verdict here and, per mechanism and start, the
        share of the study's sampled space where it is reproduced; a pointer to the study
        when ``shares`` is None.
    """
    lines = ["## How each verdict moves across the mechanisms and starts", ""]
    if not shares:
        lines += [
            "Not measured in this run: `knee-testbed thesis ch4 --mechanisms-study FOLDER` adds "
            "the shares of a finished `knee-testbed thesis mechanisms` study here.",
            "",
        ]
        return lines
    by_start = shares["by_start"]
    columns = [(m, start) for m in by_start for start in by_start[m]]
    lines += [
        "The share of the mechanisms study's sampled space (each mechanism's own parameters, "
        "the plant's and the laws' open ones; renders/README.md) where each finding is "
        "reproduced, per mechanism and `start_spread` (0: every play closed, 1: uniform):",
        "",
        "| finding | verdict here | " + " | ".join(f"{m}, {s}" for m, s in columns) + " |",
        "| --- | --- |" + " ---: |" * len(columns),
    ]
    for f in findings:
        if f["id"] not in by_start[columns[0][0]][columns[0][1]]:
            continue
        cells = [by_start[m][s][f["id"]] for m, s in columns]
        text = ["n/a" if c != c else f"{100 * c:.0f} %" for c in cells]
        lines.append(f"| {f['id']} | {f['verdict']} | " + " | ".join(text) + " |")
    lines.append("")
    return lines


def findings_markdown(
    findings: Sequence[dict[str, str]],
    rows: Sequence[dict[str, Any]],
    outcomes: dict[str, dict[str, Any]],
    config: dict[str, Any],
    shares: dict[str, Any] | None = None,
) -> str:
    """findings.md: the setting, Table 4.4, each finding, the anomalies and the laws' notes.

    Parameters
    ----------
    findings : Sequence of dict
        The findings (``build_findings``).
    rows : Sequence of dict
        Table 4.4's rows (``table_rows``).
    outcomes : dict of str to dict
        The runs' outcomes, by key.
    config : dict
        The chapter's config (``duration`` and the settings).
    shares : dict, optional
        A mechanisms study's shares, shown per finding (``movement_markdown``).

    Returns
    -------
    str
        The Markdown text.
    """
    lines = [*_setting_lines(config), "## Findings", ""]
    lines += ["| # | the thesis | the testbed | verdict |", "| --- | --- | --- | --- |"]
    for i, f in enumerate(findings, 1):
        measured = f["measured"].replace("|", "\\|")
        lines.append(f"| {i} | {f['claim']} | {measured} | **{f['verdict']}** |")
    lines.append("")
    for i, f in enumerate(findings, 1):
        lines += [
            f"### {i}. {f['claim']}",
            "",
            f"- Verdict: **{f['verdict']}**",
            f"- Criterion: {f['criterion']}",
            f"- Measured: {f['measured']}",
            f"- Mechanism: {f['mechanism']}",
            "",
        ]
    lines += movement_markdown(findings, shares)
    lines += ["## Table 4.4 in simulation", "", table_markdown(rows)]
    lines += _trouble_lines(rows, outcomes)
    lines += [
        "",
        "## Figures",
        "",
        "fig4_9.png-fig4_11.png (optimal, C/c = 1, 1.05, 1.1), fig4_12.png-fig4_14.png (PID, "
        "robust, adaptive on `full`), fig4_15.png-fig4_16.png (robust, adaptive on `sandwiched`, "
        "with their commands), neural_jitter.png (the neural command and the motor's response on "
        "`full`, against PID's command).",
        "",
    ]
    return "\n".join(lines)


def _setting_lines(config: dict[str, Any]) -> list[str]:
    """findings.md's title and its setting: the task, the fidelities, the mount, the start."""
    p = nominal_params()
    half_gap = p.total_gap_deg / 2
    return [
        "# Thesis chapter 4 on the simulated NUSBIP-I knee",
        "",
        f"Every registered law on {config['duration']:g} s of `{TASK}` (30 deg, 60 s period), seed "
        f"{SEED}, each with its default gains (Table 4.4's where the thesis gives them), at the "
        "three fidelity levels: `ideal` (static backlash, one rigid gap), `sandwiched` (motor and "
        "load dynamics, one spring-damper gap of the total width, no friction: the thesis's "
        "Figs. 4.9-4.11 and 4.15-4.16), `full` (three gaps, dry friction, shank compliance, "
        "quantised encoders, mesh-gap drift). The optimal law's gap estimate is swept on "
        f"`{OPTIMAL_FIDELITY}`, where the true half gap is c = {half_gap:.2f} deg (the total of the "
        "three stages). Thresholds and criteria are fixed in `knee_testbed/studies/thesis/ch4/criteria.py`; "
        "the verdicts follow from them. The mount's mechanism is "
        f"{mechanism_of(p.mount_mechanism).number}, {mechanism_of(p.mount_mechanism).name} "
        "(`runs.CHAPTER_PARAMS`: the thesis's own explanation, sec. 4.4.2), and every episode "
        "starts with each play stage closed at the end the first motion loads and the shank at "
        "rest (`start_spread` = 0, sec. 4.4.2: 'At the beginning, the motor and the shank are "
        "well contact').",
        "",
    ]


def _trouble_lines(
    rows: Sequence[dict[str, Any]], outcomes: dict[str, dict[str, Any]]
) -> list[str]:
    """The diverged, failed or saturated runs, and the laws that do not work on `ideal`."""
    notes = anomalies(outcomes)
    lines = ["## Diverged, failed or saturated runs", ""]
    if notes:
        for key, note in notes:
            name = _law(key)
            extra = f": {LAW_NOTES[name]}" if name in LAW_NOTES else ""
            lines.append(f"- {note}{extra}")
    else:
        lines.append("- none")
    v = OutcomeView(outcomes)
    lines += ["", f"## Laws that do not work on the `ideal` model ({WORKS})", ""]
    failing = [r["controller"] for r in rows if r["fidelity"] == "ideal"]
    failing = [name for name in failing if not v.works(f"{name}/ideal")]
    for name in failing:
        extra = f" ({LAW_NOTES[name]})" if name in LAW_NOTES else ""
        lines.append(f"- {v.summary(f'{name}/ideal')}{extra}")
    for key in outcomes:
        if key.count("/") >= 2 and key.split("/")[1] == "ideal":
            lines.append(f"- variant: {v.summary(key)}")
    if not failing:
        lines.append("- none")
    return lines
