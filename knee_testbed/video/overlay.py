"""Text on video frames: pre-rendered glyphs (DejaVu Sans Mono, shipped with matplotlib) with an outline, and label strips."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def outline(
    frame: np.ndarray, x: int, y: int, w: int, h: int, colour: tuple[int, int, int]
) -> None:
    """A 2-pixel rectangle outline, clipped to the frame."""
    height, width = frame.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, width), min(y + h, height)
    for rows, cols in (
        (slice(y0, y0 + 2), slice(x0, x1)),
        (slice(y1 - 2, y1), slice(x0, x1)),
        (slice(y0, y1), slice(x0, x0 + 2)),
        (slice(y0, y1), slice(x1 - 2, x1)),
    ):
        frame[rows, cols] = colour


class TextPainter:
    """Monospaced text blended onto RGB frames from pre-rendered glyphs (DejaVu Sans Mono).

    The font ships with matplotlib; PIL renders each glyph once, drawing is numpy only.
    """

    CHARS = "".join(chr(code) for code in range(32, 127)) + "°±"

    def __init__(self, size: int) -> None:
        from PIL import Image, ImageDraw, ImageFont

        font_path = (
            Path(__import__("matplotlib").get_data_path()) / "fonts" / "ttf" / "DejaVuSansMono.ttf"
        )
        try:
            font = ImageFont.truetype(str(font_path), size)
        except OSError:  # pragma: no cover - matplotlib always ships it
            font = ImageFont.load_default()
        ascent, descent = font.getmetrics()
        self.height = ascent + descent
        self.width = max(1, round(font.getlength("M")))
        self._glyphs: dict[str, np.ndarray] = {}
        for char in self.CHARS:
            image = Image.new("L", (self.width, self.height), 0)
            ImageDraw.Draw(image).text((0, 0), char, fill=255, font=font)
            self._glyphs[char] = np.asarray(image, dtype=np.float32)[:, :, None] / 255.0
        self._cache: dict[str, np.ndarray] = {}

    def mask(self, text: str) -> np.ndarray:
        """Alpha (height x width*len x 1) of a line of text; unknown characters become '?'."""
        mask = self._cache.get(text)
        if mask is None:
            glyphs = [self._glyphs.get(char, self._glyphs["?"]) for char in text] or [
                self._glyphs[" "]
            ]
            mask = np.concatenate(glyphs, axis=1)
            if len(self._cache) < 256:
                self._cache[text] = mask
        return mask

    def draw(self, frame: np.ndarray, x: int, y: int, text: str, colour=(255, 255, 255)) -> None:
        mask = self.mask(text)
        h = min(mask.shape[0], frame.shape[0] - y)
        w = min(mask.shape[1], frame.shape[1] - x)
        if h <= 0 or w <= 0 or x < 0 or y < 0:
            return
        region = frame[y : y + h, x : x + w]
        alpha = mask[:h, :w]
        region[:] = (region * (1.0 - alpha) + np.asarray(colour, dtype=np.float32) * alpha).astype(
            np.uint8
        )

    def size(self, rows: Sequence[tuple[str, str]]) -> tuple[int, int]:
        """Width and height in pixels of ``block(rows)``."""
        left = max(len(a) for a, _ in rows)
        right = max(len(b) for _, b in rows)
        columns = left + (right + 1 if right else 0)
        pad = max(2, self.height // 4)
        return columns * self.width + 2 * pad, len(rows) * self.height + 2 * pad

    def block(self, frame: np.ndarray, x: int, y: int, rows: Sequence[tuple[str, str]]) -> int:
        """Two columns of text on a darkened box at (x, y); returns the box's bottom."""
        left = max(len(a) for a, _ in rows)
        pad = max(2, self.height // 4)
        w, h = self.size(rows)
        box = frame[max(y, 0) : max(y + h, 0), max(x, 0) : max(x + w, 0)]
        np.right_shift(box, 1, out=box)  # halve the brightness behind the text
        for index, (a, b) in enumerate(rows):
            line_y = y + pad + index * self.height
            self.draw(frame, x + pad, line_y, a, (225, 225, 225))
            if b:
                self.draw(frame, x + pad + (left + 1) * self.width, line_y, b)
        return y + h


def label_strip(text: str, width: int, height: int) -> np.ndarray:
    """A dark strip with ``text`` in white (PIL's bundled font), width x height x 3."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.new("RGB", (width, height), (24, 26, 30))
    draw = ImageDraw.Draw(image)
    size = max(10, int(height * 0.62))
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    draw.text((8, height / 2), text, fill=(240, 240, 240), font=font, anchor="lm")
    return np.asarray(image)
