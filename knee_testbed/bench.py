"""Benchmarks, all of them: speeds measured in one run (``knee-testbed bench``, ``make bench``).

- ``bench_physics``: ``load()``'s Environment loop against a bare ``mj_step`` loop on the
  same model and controller;
- ``bench_render``: video frames per second with each costly option, and a run's video time;
- ``bench_sweep``: one sweep on local pools of 1 and 2 workers and on a Dask LocalCluster.

Nothing here is asserted by a test: speed is measured, never assumed.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco

from knee_testbed.video.settings import VideoSettings


def bench_physics(duration: float, rounds: int = 3) -> dict[str, float]:
    """Full-fidelity knee, PID at 1 kHz on track_sine: load()'s Environment vs bare mj_step.

    Both loops run ``rounds`` times, interleaved, on the same model; each keeps its
    fastest round (other load on the machine only ever slows a round down), and the
    ratio compares those.
    """
    import controllers
    from knee_testbed.tasks import load

    env = load("track_sine", fidelity="full", seed=0, environment_kwargs={"time_limit": duration})
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    knee = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, "knee")
    n_sub = physics.params.n_sub_steps
    n_control = int(round(duration / physics.params.control_period))
    policy = controllers.make("pid")

    def environment_loop() -> float:
        time_step = env.reset()
        policy.reset()
        start = time.perf_counter()
        while not time_step.last():
            time_step = env.step(policy(time_step))
        return time.perf_counter() - start

    def bare_loop() -> float:
        # Same model (the plant is in it), same law, no dm_control: read the knee angle,
        # set ctrl, one mj_step call for the control period.
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        law = controllers.make("pid").law
        reference = env.task.reference
        start = time.perf_counter()
        for _ in range(n_control):
            data.ctrl[0] = law(reference(data.time)[0], data.ten_length[knee])
            mujoco.mj_step(model, data, n_sub)
        return time.perf_counter() - start

    env_wall, bare_wall = math.inf, math.inf
    for _ in range(rounds):
        env_wall = min(env_wall, environment_loop())
        bare_wall = min(bare_wall, bare_loop())
    return {
        "simulated_s": duration,
        "rounds_best_of": rounds,
        "physics_steps_per_control_step": n_sub,
        "env_realtime_factor": duration / env_wall,
        "bare_realtime_factor": duration / bare_wall,
        "env_over_bare_time": env_wall / bare_wall,
        "env_us_per_control_step": env_wall / n_control * 1e6,
        "bare_us_per_control_step": bare_wall / n_control * 1e6,
    }


def frame_times(
    variants: dict[str, VideoSettings], frames: int = 15, rounds: int = 8
) -> dict[str, float]:
    """Seconds per rendered frame of each variant on the knee scene, readback and overlay included.

    All renderers live in one process and take turns, ``rounds`` times; the best round
    counts, so that other load on the machine biases no variant against another.
    """
    from knee_testbed.tasks import load
    from knee_testbed.video.frames import FrameInfo, FrameRenderer

    env = load("track_sine", seed=0)
    env.reset()
    physics = env.physics
    data = physics.data.ptr
    info = FrameInfo(0.0, 0.3, physics.knee_angle(), 0.5, physics.play_angle(), (-0.2, 0.2), 0)
    renderers = {
        name: FrameRenderer(physics.model.ptr, data, settings, "bench")
        for name, settings in variants.items()
    }
    best = dict.fromkeys(variants, math.inf)
    try:
        for renderer in renderers.values():
            renderer.render(data, info)
        for _ in range(rounds):
            for name, renderer in renderers.items():
                start = time.perf_counter()
                for _ in range(frames):
                    renderer.render(data, info)
                best[name] = min(best[name], (time.perf_counter() - start) / frames)
    finally:
        for renderer in renderers.values():
            renderer.close()
    return best


def bench_render(duration: float = 100.0) -> dict[str, float]:
    """Frames per second at the default size (and with each costly option), and a run's video time.

    The run is PID on track_sine for ``duration`` simulated seconds, with and without
    its video (default settings), written to a temporary folder.
    """
    from knee_testbed.experiment import run_experiment

    default = VideoSettings()
    results: dict[str, float] = {}
    variants = {
        "default": default,
        "msaa4": dataclasses.replace(default, multisample=4),
        "shadows": dataclasses.replace(default, shadows=True),
        "skybox": dataclasses.replace(default, skybox=True),
        "no_inset_no_ghost": dataclasses.replace(default, inset=False, ghost=False),
        "320x240": dataclasses.replace(default, width=320, height=240),
        "960x720": dataclasses.replace(default, width=960, height=720),
    }
    for name, seconds in frame_times(variants).items():
        settings = variants[name]
        results[f"fps_{name}_{settings.width}x{settings.height}"] = 1.0 / seconds
        results[f"ms_per_frame_{name}"] = seconds * 1e3
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        run_experiment("pid", duration=duration, out=Path(folder) / "novideo", video=False)
        no_video = time.perf_counter() - start
        start = time.perf_counter()
        run = run_experiment("pid", duration=duration, out=Path(folder) / "video", video=default)
        with_video = time.perf_counter() - start
    results.update(
        run_simulated_s=duration,
        run_wall_s_without_video=no_video,
        run_wall_s_with_video=with_video,
        video_frames=float(run.metrics["video_frames"]),
        video_wall_s=with_video - no_video,
        video_fps_achieved=run.metrics["video_frames"] / max(with_video - no_video, 1e-9),
    )
    return results


def bench_sweep(
    duration: float = 100.0, *, dask: bool = True, repeats: int = 2
) -> dict[str, float]:
    """Wall time of one sweep of 8 full-fidelity runs of ``0.4 * duration`` simulated
    seconds each (pid on track_sine, mesh gap x leg length) on a local pool of 1 and of 2
    workers and on a Dask LocalCluster of 2, end to end (workers' start-up included),
    the best of ``repeats`` interleaved rounds (other load on the machine only slows a
    round down); and whether all of them gave the same rows."""
    from knee_testbed.executors import DaskExecutor, LocalPool
    from knee_testbed.sweep.axes import parse_axis
    from knee_testbed.sweep.results import comparable_rows, read_results
    from knee_testbed.sweep.runner import run_sweep
    from knee_testbed.sweep.spec import build_spec

    run_time = max(0.5, 0.4 * duration)
    spec = build_spec(
        controllers=["pid"],
        duration=run_time,
        axes=[
            parse_axis("mesh_gap_deg", "1.5:3.0:4", sample=False),
            parse_axis("leg_length", "0.35,0.45", sample=False),
        ],
    )
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    walls: dict[str, list[float]] = {}
    rows: list[set] = []
    makers: dict[str, Callable[[], Any]] = {
        "pool1": lambda: LocalPool(1),
        "pool2": lambda: LocalPool(2),
    }
    if dask:
        try:
            import distributed  # noqa: F401
        except ImportError:
            pass
        else:
            makers["dask2"] = lambda: DaskExecutor(local_workers=2, processes=True)
    with tempfile.TemporaryDirectory(prefix="knee-bench-sweep-") as scratch:
        for round_ in range(max(1, repeats)):
            for name, make in makers.items():
                folder = Path(scratch) / f"{name}-{round_}"
                start = time.perf_counter()
                with make() as executor:
                    summary = run_sweep(spec, folder, executor)
                walls.setdefault(name, []).append(time.perf_counter() - start)
                if summary.counts["ok"] != summary.total:
                    raise RuntimeError(f"bench sweep on {name}: {summary.line()}")
                rows.append(comparable_rows(read_results(folder)[1]))
    best = {name: min(times) for name, times in walls.items()}
    result = {
        "runs": float(len(spec.expand())),
        "run_simulated_s": run_time,
        "rounds": float(max(1, repeats)),
        "load_average_1min_before": load,
        "pool1_wall_s": best["pool1"],
        "pool2_wall_s": best["pool2"],
        "speedup_2_over_1": best["pool1"] / best["pool2"],
    }
    if "dask2" in best:
        result["dask_local2_wall_s"] = best["dask2"]
        result["dask_local2_speedup_over_1"] = best["pool1"] / best["dask2"]
    result["same_rows_all_executors"] = float(all(r == rows[0] for r in rows))
    # Rows that differ would mean a non-deterministic run (or source edited mid-bench).
    result["rows_differing"] = float(max(len(r ^ rows[0]) for r in rows) / 2)
    return result
