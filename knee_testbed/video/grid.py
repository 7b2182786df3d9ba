"""Several runs' videos as one: labelled panels in a grid, in time sync."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from knee_testbed.video.encode import VideoWriter, read_frames
from knee_testbed.video.overlay import label_strip


def grid_shape(n: int) -> tuple[int, int]:
    """(rows, cols) for n panels: few empty cells, not too tall."""
    best = None
    for cols in range(1, n + 1):
        rows = math.ceil(n / cols)
        score = (rows * cols - n, abs(cols / rows - 2.0))
        if best is None or score < best[0]:
            best = (score, (rows, cols))
    assert best is not None
    return best[1]


def compose_grid(
    videos: Sequence[Path],
    labels: Sequence[str],
    out_path: Path,
    *,
    max_width: int = 1280,
    crf: int = 23,
    preset: str = "veryfast",
    progress: bool = False,
    n_frames: int | None = None,
) -> int:
    """Tiles run videos into one, a labelled panel each, frame by frame (time-synchronous).

    All videos must share frame rate and size. ffmpeg scales each panel (area filter)
    so that the grid fits ``max_width``; a shorter video (a diverged run) holds its last
    frame. ``n_frames`` only sizes the progress bar. Returns the number of frames written.
    """
    from tqdm import tqdm

    if not videos or len(videos) != len(labels):
        raise ValueError("compose_grid: give one label per video, at least one video")
    metas = []
    for path in videos:
        meta, frames = read_frames(path)
        frames.close()
        metas.append(meta)
    sizes = {tuple(meta["size"]) for meta in metas}
    rates = {round(float(meta["fps"]), 3) for meta in metas}
    if len(sizes) != 1 or len(rates) != 1:
        raise ValueError("compose_grid: the videos differ in size or frame rate")
    (width, height), fps = sizes.pop(), float(metas[0]["fps"])
    rows, cols = grid_shape(len(videos))
    scale = min(1.0, max_width / (cols * width))
    panel_w, panel_h = int(width * scale) // 2 * 2, int(height * scale) // 2 * 2
    label_h = max(18, panel_h // 12) // 2 * 2
    cell_h = panel_h + label_h
    grid_w, grid_h = cols * panel_w, rows * cell_h
    canvas = np.zeros((grid_h, grid_w, 3), dtype=np.uint8)
    cells = []
    for index, label in enumerate(labels):
        row, col = divmod(index, cols)
        x, y = col * panel_w, row * cell_h
        canvas[y : y + label_h, x : x + panel_w] = label_strip(label, panel_w, label_h)
        cells.append((y + label_h, x))
    scaling = [] if scale == 1.0 else ["-vf", f"scale={panel_w}:{panel_h}:flags=area"]
    readers = [read_frames(path, scaling)[1] for path in videos]
    live = [True] * len(readers)
    bar = tqdm(
        total=n_frames, desc="comparison video", unit="frame", disable=not progress, leave=False
    )
    try:
        with VideoWriter(out_path, grid_w, grid_h, fps, crf, preset) as writer:
            while True:
                for index, reader in enumerate(readers):
                    if not live[index]:
                        continue
                    frame = next(reader, None)
                    if frame is None:
                        live[index] = False  # holds its last frame
                        continue
                    y, x = cells[index]
                    canvas[y : y + panel_h, x : x + panel_w] = np.frombuffer(
                        frame, dtype=np.uint8
                    ).reshape(panel_h, panel_w, 3)
                if not any(live):
                    break
                writer.add(canvas)
                bar.update()
            return writer.frames
    finally:
        bar.close()
        for reader in readers:
            reader.close()
