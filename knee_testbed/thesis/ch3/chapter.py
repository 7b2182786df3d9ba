"""Thesis chapter 3's describing-function position controller, reproduced.

Hu (2005), sec. 3.3-3.4, on the MuJoCo camera_pan plant (Fig. 3.2, Table 3.1; see
knee_testbed.camera_pan): a 1 rad step under

- ``pid_no_backlash`` / ``pid_backlash``: C = 5.5 + 1.2 s + 12/s (eq. 3.9) alone, its
  derivative on the measurement through a first-order filter of 10 ms (N = 100 rad/s;
  ``controllers.pid.PIDLaw``), without and with the 10 deg half-gap backlash;
- ``compensated_backlash`` / ``compensated_no_backlash``: eq. 3.3 with P = 100 + 30/s and
  Q = 1/((tau s)^2 + tau s + 1), tau = 3 ms (``controllers.df_compensator``).

The thesis's simulations are continuous time; the laws here run at ``--rate`` (default
50 kHz, Tustin discretisation) with zero-order hold, which is fast enough for the
published inner loop (it needs more than 10 kHz even without backlash). The describing
function analysis the thesis skipped (the loop the backlash really sees, P Q (1 + C G),
against -1/N(A), continuous and as sampled) and a study follow: the compensated step with
backlash over P's k_p, Q's tau, the control rate and the voltage limit (``STUDY_GRID``,
plus ``STUDY_REFINEMENT`` around its best corner), each run classified by ``classify``
(the spec counts as met only if the response also settles on the target).

Output folder (``--out``, default renders/thesis_ch3; written to a temporary sibling and
renamed at the end): fig3_8.png ... fig3_12.png, nyquist.png, study.png (not with
``--no-study``), fig4_7.png (Su's hysteresis, eq. 4.4, for chapter 4), metrics.json,
findings.md, config.json.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from controllers.df_compensator import THESIS_CH3
from knee_testbed.camera_pan import CameraPanParams, StepRun
from knee_testbed.output import check_out, provenance, staged_folder, write_json
from knee_testbed.thesis.ch3.cases import CASES, DERIVATIVE_TAU, extra_cases, run_case
from knee_testbed.thesis.ch3.figures import metrics_text, write_figures
from knee_testbed.thesis.ch3.findings import build_findings, findings_markdown
from knee_testbed.thesis.ch3.loops import describing_function_analysis
from knee_testbed.thesis.ch3.study import STUDY_GRID, STUDY_REFINEMENT, grid_size, run_study


def reproduce(
    out: str | Path,
    *,
    duration: float = 10.0,
    control_rate: float = 50_000.0,
    step: float = 1.0,
    with_study: bool = True,
    study_duration: float = 2.0,
    jobs: int = 1,
) -> Path:
    """The chapter into the folder ``out`` (written whole or not at all); returns its path."""
    plant = CameraPanParams()
    steps = plant.timestep * control_rate
    if abs(round(1.0 / steps) * steps - 1.0) > 1e-6 or round(1.0 / steps) < 1:
        raise ValueError(
            f"--rate: 1/{control_rate:g} s must be a whole number of {plant.timestep:g} s physics steps"
        )
    if duration < 0.1 or study_duration < 0.1:
        raise ValueError("--duration and --study-duration must be at least 0.1 s")
    final = check_out(out)
    with staged_folder(final) as tmp:
        started = time.perf_counter()
        runs: dict[str, StepRun] = {}
        cases: dict[str, dict[str, Any]] = {}
        for name in CASES:
            runs[name], cases[name] = run_case(
                name, duration=duration, control_rate=control_rate, step=step
            )
            print(f"thesis ch3: {name}: {metrics_text(cases[name])}", file=sys.stderr)
        extra = extra_cases(plant, duration=duration, control_rate=control_rate, step=step)
        analysis = describing_function_analysis(plant, control_rate)
        analysis["extra_cases"] = extra
        cases_wall = time.perf_counter() - started
        study = None
        if with_study:
            n_points = grid_size(STUDY_GRID) + grid_size(STUDY_REFINEMENT)
            print(f"thesis ch3: study over {n_points} points ...", file=sys.stderr)
            study = run_study(
                STUDY_GRID,
                refinement=STUDY_REFINEMENT,
                duration=study_duration,
                step=step,
                jobs=jobs,
            )
        write_figures(
            tmp,
            runs,
            cases,
            analysis,
            study,
            plant,
            duration=duration,
            control_rate=control_rate,
            step=step,
        )
        config = {
            "duration": duration,
            "control_rate": control_rate,
            "step": step,
            "discretisation": "scipy.signal.cont2discrete, bilinear (Tustin), at the control rate; ZOH on the motor",
            "pid": {
                **{k: THESIS_CH3[k] for k in ("kp", "ki", "kd")},
                "derivative_tau": DERIVATIVE_TAU,
            },
            "compensator": {k: THESIS_CH3[k] for k in ("comp_kp", "comp_ki", "filter_tau")},
            "plant": {
                **{k: getattr(plant, k) for k in plant.__dataclass_fields__},
                "motor_time_constant": plant.motor_time_constant,
            },
            "wall_time_cases": cases_wall,
            "wall_time_study": None if study is None else study["wall_time"],
            "wall_time_total": time.perf_counter() - started,
        }
        analysis["config"] = config
        findings = build_findings(cases, extra, analysis, study, control_rate, step)
        metrics = {**cases, "study": study if study is not None else {"skipped": True}}
        metrics["analysis"] = analysis
        metrics["findings"] = findings
        write_json(tmp / "metrics.json", metrics)
        write_json(tmp / "config.json", {**provenance("thesis_ch3"), **config})
        (tmp / "findings.md").write_text(findings_markdown(findings, cases, config))
    for f in findings:
        print(f"thesis ch3: {f['verdict']}: {f['claim']}", file=sys.stderr)
    print(f"thesis ch3: wrote {final}")
    return final
