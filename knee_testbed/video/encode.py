"""H.264 through imageio-ffmpeg's bundled ffmpeg (no system ffmpeg needed): writing, reading, probing."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def ffmpeg_exe() -> str:
    """imageio-ffmpeg's bundled ffmpeg, also handed to mediapy.

    Returns
    -------
    str
        The ffmpeg executable's path.
    """
    import imageio_ffmpeg
    import mediapy

    path = imageio_ffmpeg.get_ffmpeg_exe()
    mediapy.set_ffmpeg(path)
    return path


class VideoWriter:
    """H.264 mp4 through mediapy and the bundled ffmpeg; browser-ready (yuv420p, faststart).

    A context manager: leaving it closes the file.

    Parameters
    ----------
    path : Path
        The mp4 file written.
    width, height : int
        Frame size, px (even).
    fps : float
        Frame rate, frames per second.
    crf : int
        H.264 constant rate factor.
    preset : str
        x264 preset.
    """

    def __init__(
        self,
        path: Path,
        width: int,
        height: int,
        fps: float,
        crf: int = 23,
        preset: str = "veryfast",
    ):
        import mediapy

        ffmpeg_exe()
        self.path = Path(path)
        self.frames = 0
        self._writer = mediapy.VideoWriter(
            self.path,
            shape=(height, width),
            fps=fps,
            codec="h264",
            crf=crf,
            encoded_format="yuv420p",
            ffmpeg_args=["-preset", preset, "-movflags", "+faststart", "-profile:v", "high"],
        )
        self._writer.__enter__()

    def add(self, frame: np.ndarray) -> None:
        """Encode one frame.

        Parameters
        ----------
        frame : numpy.ndarray of uint8, shape (height, width, 3)
            The RGB frame.
        """
        self._writer.add_image(np.ascontiguousarray(frame))
        self.frames += 1

    def close(self) -> None:
        """Finish the file (once; later calls do nothing)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_frames(path: Path, output_params: Sequence[str] = ()) -> tuple[dict[str, Any], Any]:
    """A video's metadata and its frames, by imageio-ffmpeg's reader.

    Parameters
    ----------
    path : Path
        The video file.
    output_params : Sequence of str
        Further ffmpeg output arguments (e.g. a scale filter).

    Returns
    -------
    meta : dict
        The reader's metadata (``size``, ``fps``, ``codec``, ``pix_fmt``, ...).
    frames : generator
        The RGB frames, each as bytes; close it when done.
    """
    import logging

    import imageio_ffmpeg

    # It warns when ffmpeg scales the frames, which is what is asked for here.
    logging.getLogger("imageio_ffmpeg").setLevel(logging.ERROR)
    frames = imageio_ffmpeg.read_frames(str(path), output_params=list(output_params))
    return next(frames), frames


def video_info(path: Path) -> dict[str, Any]:
    """Frame count, frame rate, duration and size of a video file (decoded by the bundled ffmpeg).

    Parameters
    ----------
    path : Path
        The video file.

    Returns
    -------
    dict
        ``frames``, ``seconds`` (s), ``fps``, ``width``, ``height`` (px), ``codec`` and
        ``pix_fmt``.
    """
    import imageio_ffmpeg

    meta, frames = read_frames(path)
    frames.close()
    count, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    width, height = meta["size"]
    return {
        "frames": count,
        "seconds": seconds,
        "fps": float(meta["fps"]),
        "width": width,
        "height": height,
        "codec": meta.get("codec"),
        "pix_fmt": meta.get("pix_fmt"),
    }
