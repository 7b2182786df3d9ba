"""Text on video frames: pre-rendered glyphs (DejaVu Sans Mono, shipped with matplotlib) with an outline, and label strips."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def outline(
    frame: np.ndarray, x: int, y: int, w: int, h: int, colour: tuple[int, int, int]
) -> None:
    """A 2-pixel rectangle outline, clipped to the frame (drawn in place).

    Parameters
    ----------
    frame : numpy.ndarray of uint8, shape (height, width, 3)
        The frame drawn on.
    x, y : int
        The rectangle's top left corner, px from the frame's top left.
    w, h : int
        Its width and height, px.
    colour : tuple of int
        RGB, 0-255.
    """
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
    Printable ASCII, ``°`` and ``±`` are drawn; other characters as ``?``.

    Parameters
    ----------
    size : int
        The font size, px.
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
        ink = np.flatnonzero(self._glyphs["H"].max(axis=(1, 2)) > 0.5)
        self.cap_height = int(ink[-1] - ink[0] + 1) if ink.size else self.height
        """Rows of ink of a capital H (px)."""

    def mask(self, text: str) -> np.ndarray:
        """The alpha mask of a line of text; unknown characters become '?'.

        Parameters
        ----------
        text : str
            The line (empty: one space).

        Returns
        -------
        numpy.ndarray of float32, shape (height, width * len(text), 1)
            Alpha, 0 to 1 (cached for up to 256 lines).
        """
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
        """Blend a line of text onto the frame, its top left at (x, y); clipped to the frame.

        Nothing is drawn if (x, y) lies outside the frame.

        Parameters
        ----------
        frame : numpy.ndarray of uint8, shape (height, width, 3)
            The frame drawn on, in place.
        x, y : int
            The text's top left, px from the frame's top left.
        text : str
            The line.
        colour : tuple of int
            RGB, 0-255.
        """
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
        """Width and height in pixels of ``block(rows)``.

        Parameters
        ----------
        rows : Sequence of tuple of str
            The block's rows, ``(left, right)``.

        Returns
        -------
        tuple of int
            ``(width, height)``, px, padding included.
        """
        left = max(len(a) for a, _ in rows)
        right = max(len(b) for _, b in rows)
        columns = left + (right + 1 if right else 0)
        pad = max(2, self.height // 4)
        return columns * self.width + 2 * pad, len(rows) * self.height + 2 * pad

    def block(self, frame: np.ndarray, x: int, y: int, rows: Sequence[tuple[str, str]]) -> int:
        """Two columns of text on a darkened box at (x, y), drawn in place.

        Parameters
        ----------
        frame : numpy.ndarray of uint8, shape (height, width, 3)
            The frame drawn on.
        x, y : int
            The box's top left, px from the frame's top left.
        rows : Sequence of tuple of str
            ``(left, right)`` per row: a grey label and a white value.

        Returns
        -------
        int
            The box's bottom, px from the frame's top.
        """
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


def painter_for_cap(cap_px: float) -> TextPainter:
    """The smallest TextPainter whose capitals are at least ``cap_px`` tall.

    Parameters
    ----------
    cap_px : float
        The least height of a capital H, px.

    Returns
    -------
    TextPainter
        The painter.
    """
    size = max(6, int(cap_px / 0.75))
    painter = TextPainter(size)
    while painter.cap_height < cap_px:
        size += 1
        painter = TextPainter(size)
    return painter


def label_strip(text: str, width: int, height: int) -> np.ndarray:
    """A dark strip with ``text`` in white (PIL's bundled font).

    The font fills about 62 % of the strip's height, less if the text would not fit.

    Parameters
    ----------
    text : str
        The label.
    width, height : int
        The strip's size, px.

    Returns
    -------
    numpy.ndarray of uint8, shape (height, width, 3)
        The strip, RGB.
    """
    from PIL import Image, ImageDraw, ImageFont

    image = Image.new("RGB", (width, height), (24, 26, 30))
    draw = ImageDraw.Draw(image)
    size = max(10, int(height * 0.62))
    while True:
        try:
            font = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1
            font = ImageFont.load_default()
            break
        if size <= 10 or draw.textlength(text, font=font) <= width - 16:
            break
        size -= 1
    draw.text((8, height / 2), text, fill=(240, 240, 240), font=font, anchor="lm")
    return np.asarray(image)
