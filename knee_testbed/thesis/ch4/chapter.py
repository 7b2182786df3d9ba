"""Thesis chapter 4's controller evaluation, in simulation.

Hu (2005), sec. 4.3-4.5, Table 4.4, Figs. 4.9-4.16, on the MuJoCo knee
(``knee_testbed.tasks``, ``models/README.md``): every registered law (read from
``controllers.REGISTRY`` at run time, each with its defaults, i.e. Table 4.4's gains
where the thesis gives them) on 100 s of ``track_sine`` (30 deg, 60 s period) at every
fidelity level, seed 0, no video; plus the runs behind the findings:

- the optimal law's gap estimate C/c = 1, 1.05, 1.1 (Figs. 4.9-4.11) on the
  ``sandwiched`` model: the thesis simulated "a link with motor dynamics" (eq. 4.1) with
  a sandwiched backlash and no friction, which is that level (one lumped gap, the total
  of the three stages, so c = 13 deg here against the thesis's c = 1);
- PID on ``full`` without the mount's dry friction (``mount_friction = 0``) and with a
  friction that carries the hanging shank over the whole stroke (1.25 m g l sin A), to
  isolate friction's role in sec. 4.4.2's explanation;
- PID, robust and adaptive on ``full`` without the mount's set-screw clamp
  (``mount_clamp_torque = 0``), to show what the clamp and its loosening do (sec. 4.2);
- ``inverse`` on ``ideal`` with ``branch_by_load = 1`` (the remedy its docstring gives
  for the classical branch rule; not a thesis law).

Each finding is a thesis conclusion with a numeric criterion stated beside it (the
constants below); the verdict (reproduced / partly / not reproduced) follows from the
runs, and the mechanism text from the numbers.

Runs go through the testbed's process pool (``knee_testbed.executors``, ``--workers``, default 2).
Output folder (``--out``, default renders/thesis_ch4; written to a temporary sibling and
renamed at the end; an existing folder is replaced only if it is empty or an earlier
output of this command): table.csv and table.md (controller x fidelity), fig4_9.png ...
fig4_16.png, neural_jitter.png, metrics.json (every run's metrics and signal statistics,
keyed ``controller/fidelity[/overrides]``, and the findings), findings.md (each of the
thesis's conclusions against the measured numbers, with its criterion and verdict),
config.json.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from knee_testbed.output import check_out, provenance, staged_folder, write_json
from knee_testbed.thesis.ch4.criteria import nominal_params
from knee_testbed.thesis.ch4.execute import run_all
from knee_testbed.thesis.ch4.figures import write_figures
from knee_testbed.thesis.ch4.findings import build_findings, findings_markdown
from knee_testbed.thesis.ch4.runs import (
    DEFAULT_DURATION,
    FIDELITIES,
    GAP_RATIOS,
    KIND,
    OPTIMAL_FIDELITY,
    SEED,
    TASK,
    run_list,
)
from knee_testbed.thesis.ch4.table import table_csv, table_markdown, table_rows


def reproduce(
    out: str | Path,
    *,
    duration: float | None = DEFAULT_DURATION,
    workers: int = 1,
    quiet: bool = False,
) -> tuple[Path, list[str]]:
    """The chapter into the folder ``out`` (written whole or not at all): its path and the
    keys of the runs that raised (the command's exit status is 1 if there are any)."""
    from knee_testbed.run_inputs import resolve_duration

    duration = resolve_duration(TASK, duration)
    specs = run_list(duration)
    final = check_out(out)

    def report(line: str) -> None:
        if not quiet:
            print(f"thesis ch4: {line}", file=sys.stderr, flush=True)

    with staged_folder(final) as tmp:
        started = time.perf_counter()
        report(f"{len(specs)} runs of {duration:g} s on {workers} worker(s)")
        outcomes = run_all(specs, workers, report)
        runs_wall = time.perf_counter() - started
        fs = nominal_params().control_rate
        rows = table_rows(outcomes)
        figures = write_figures(tmp, outcomes, fs)
        findings = build_findings(outcomes)
        config = {
            **provenance(KIND),
            "task": TASK,
            "duration": duration,
            "seed": SEED,
            "fidelities": list(FIDELITIES),
            "optimal_fidelity": OPTIMAL_FIDELITY,
            "gap_ratios": list(GAP_RATIOS),
            "workers": workers,
            "runs": [
                {
                    "key": s.key,
                    "controller": s.controller,
                    "fidelity": s.fidelity,
                    "gains": dict(s.gains),
                    "params": dict(s.params),
                }
                for s in specs
            ],
            "figures": figures,
            "wall_time_runs": runs_wall,
        }
        metrics = {
            "runs": {key: {k: o.get(k) for k in o if k != "series"} for key, o in outcomes.items()},
            "findings": findings,
        }
        (tmp / "table.csv").write_text(table_csv(rows))
        (tmp / "table.md").write_text(table_markdown(rows))
        (tmp / "findings.md").write_text(findings_markdown(findings, rows, outcomes, config))
        config["wall_time_total"] = time.perf_counter() - started
        write_json(tmp / "metrics.json", metrics)
        write_json(tmp / "config.json", config)
    for f in findings:
        report(f"{f['verdict']}: {f['claim']}")
    failed = [key for key, o in outcomes.items() if o["error"]]
    if failed:
        print(
            f"thesis ch4: {len(failed)} run(s) raised errors: {', '.join(failed)}", file=sys.stderr
        )
    print(f"thesis ch4: wrote {final} in {time.perf_counter() - started:.0f} s")
    return final, failed
