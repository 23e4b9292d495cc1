"""Drawing into RGB arrays: anti-aliased rectangles, tick rows and text, fast enough for hundreds of frames.

A canvas is a uint8 array (H, W, 3), rows top to bottom; colours are float32 RGB triples in [0, 255]. Coordinates
are pixels, x right, y down, pixel (i, j) covering [j, j+1) x [i, i+1). Each drawing call blends only the pixels it
touches, by their coverage, so boxes move smoothly by sub-pixel amounts from frame to frame and a frame costs no
full-canvas arithmetic.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from matplotlib import font_manager, ft2font
from matplotlib.colors import to_rgb


def rgb(color: str) -> np.ndarray:
    """A matplotlib colour as a float32 RGB triple in [0, 255]."""
    return np.asarray(to_rgb(color), dtype=np.float32) * np.float32(255.0)


def as_uint8(color: np.ndarray) -> np.ndarray:
    """The uint8 pixel a full-coverage fill with ``color`` leaves, (3,)."""
    return (np.asarray(color, dtype=np.float32) + np.float32(0.5)).astype(np.uint8)


def blank(height: int, width: int, color: np.ndarray) -> np.ndarray:
    """A (height, width, 3) uint8 canvas filled with ``color``."""
    canvas = np.empty((height, width, 3), dtype=np.uint8)
    canvas[:] = as_uint8(color)
    return canvas


def _blend(region: np.ndarray, alpha: np.ndarray, color: np.ndarray) -> None:
    """region <- region + alpha (color - region), rounded; region (h, w, 3) uint8 view, alpha (h, w) in [0, 1]."""
    mixed = region.astype(np.float32)
    mixed += alpha[:, :, None] * (color - mixed)
    mixed += np.float32(0.5)
    region[...] = mixed  # the cast to uint8 truncates: with the 0.5 above, it rounds


def _coverage(lo: float, hi: float, size: int) -> tuple[int, np.ndarray]:
    """First pixel index and per-pixel coverage of the interval [lo, hi) clipped to [0, size)."""
    lo, hi = max(lo, 0.0), min(hi, float(size))
    if hi <= lo:
        return 0, _EMPTY
    first, last = int(lo), -int(-hi // 1)  # floor and ceil of non-negative numbers
    cov = np.ones(last - first, dtype=np.float32)
    if last - first == 1:
        cov[0] = hi - lo
    else:
        cov[0] = first + 1 - lo
        cov[-1] = hi - (last - 1)
    return first, cov


_EMPTY = np.zeros(0, dtype=np.float32)


def fill_rect(canvas: np.ndarray, x0: float, x1: float, y0: float, y1: float, color: np.ndarray) -> None:
    """Fill [x0, x1) x [y0, y1) (pixels, may be fractional or off canvas) with ``color``, edges by coverage."""
    h, w = canvas.shape[:2]
    i0, cy = _coverage(y0, y1, h)
    j0, cx = _coverage(x0, x1, w)
    if cy.size == 0 or cx.size == 0:
        return
    _blend(canvas[i0 : i0 + cy.size, j0 : j0 + cx.size], cy[:, None] * cx[None, :], color)


def hatch(
    canvas: np.ndarray, x0: float, x1: float, y0: float, y1: float, color: np.ndarray, period: float, width: float
) -> None:
    """Diagonal stripes (``width`` of every ``period`` pixels) over the whole pixels inside [x0, x1) x [y0, y1),
    anchored at the box's left edge so that they move with it."""
    h, w = canvas.shape[:2]
    c0, c1 = max(int(np.ceil(x0)), 0), min(int(np.floor(x1)), w)
    r0, r1 = max(int(np.ceil(y0)), 0), min(int(np.floor(y1)), h)
    if c1 <= c0 or r1 <= r0:
        return
    phase = np.add.outer(-np.arange(r0, r1, dtype=np.float32), np.arange(c0, c1, dtype=np.float32) - np.float32(x0))
    stripes = (np.mod(phase, period) < width).astype(np.float32)
    _blend(canvas[r0:r1, c0:c1], stripes, color)


def ticks(canvas: np.ndarray, xs: np.ndarray, y0: int, y1: int, color: np.ndarray, width: float = 1.0) -> None:
    """Vertical ticks of ``width`` pixels centred on each of ``xs`` (pixels), rows y0..y1; overlapping coverage
    saturates at 1."""
    h, w = canvas.shape[:2]
    row = np.zeros(w + 2, dtype=np.float32)
    lo = np.asarray(xs, dtype=np.float64) - width / 2.0
    for k in range(int(np.ceil(width)) + 1):  # each tick touches at most ceil(width) + 1 columns
        col = np.floor(lo).astype(np.int64) + k
        cov = np.clip(np.minimum(col + 1.0, lo + width) - np.maximum(col, lo), 0.0, 1.0)
        inside = (col >= 0) & (col < w)
        row += np.bincount(col[inside], weights=cov[inside], minlength=w + 2)[: w + 2].astype(np.float32)
    row = np.minimum(row[:w], 1.0)
    region = canvas[max(y0, 0) : min(y1, h)]
    _blend(region, np.broadcast_to(row[None, :], region.shape[:2]), color)


def shifted(strip: np.ndarray, offset: float, width: int) -> np.ndarray:
    """Columns [offset, offset + width) of ``strip`` (h, W, 3) uint8, a fractional offset by linear interpolation
    of neighbouring columns (what drawing the strip ``offset`` pixels further left would give, up to rounding)."""
    i = int(np.floor(offset))
    if i < 0 or i + width + 1 > strip.shape[1]:
        raise ValueError(f"columns {offset:.1f} .. {offset + width:.1f} lie outside the strip of {strip.shape[1]}")
    f = np.float32(offset - i)
    a = strip[:, i : i + width].astype(np.float32)
    a += f * (strip[:, i + 1 : i + width + 1].astype(np.float32) - a)
    a += np.float32(0.5)
    return a.astype(np.uint8)


@lru_cache(maxsize=4)
def _font(mono: bool) -> ft2font.FT2Font:
    family = "DejaVu Sans Mono" if mono else "DejaVu Sans"
    return ft2font.FT2Font(font_manager.findfont(font_manager.FontProperties(family=family)))


@lru_cache(maxsize=64)
def advance(size: float) -> float:
    """Advance [px] of one character of the (hinted) monospace font at ``size`` pixels."""
    font = _font(True)
    font.set_size(size, 72.0)
    return font.load_char(ord("0"), flags=ft2font.LoadFlags.FORCE_AUTOHINT).horiAdvance / 64.0


@lru_cache(maxsize=1024)
def mono_glyph(ch: str, size: float) -> tuple[np.ndarray, int, float]:
    """Coverage bitmap of one monospace character, its baseline row and its left bearing [px]."""
    image, baseline = glyphs(ch, size, True)
    font = _font(True)
    font.set_size(size, 72.0)
    return image, baseline, font.load_char(ord(ch), flags=ft2font.LoadFlags.FORCE_AUTOHINT).horiBearingX / 64.0


@lru_cache(maxsize=4096)
def glyphs(text: str, size: float, mono: bool = False) -> tuple[np.ndarray, int]:
    """Coverage bitmap (h, w) float32 of ``text`` at ``size`` pixels, and its baseline row from the top."""
    font = _font(mono)
    font.set_size(size, 72.0)  # at 72 dpi one point is one pixel
    font.set_text(text, 0.0, flags=ft2font.LoadFlags.FORCE_AUTOHINT)
    font.draw_glyphs_to_bitmap(antialiased=True)
    image = np.asarray(font.get_image(), dtype=np.float32) / 255.0
    baseline = image.shape[0] - int(round(font.get_descent() / 64.0))
    return image, baseline


def text_width(text: str, size: float, mono: bool = False) -> int:
    return glyphs(text, size, mono)[0].shape[1]


def draw_text(
    canvas: np.ndarray,
    text: str,
    x: float,
    baseline: float,
    size: float,
    color: np.ndarray,
    align: str = "left",
    mono: bool = False,
) -> int:
    """Draw ``text`` with its baseline at row ``baseline``, anchored at ``x`` by ``align`` (left, center, right);
    returns the x just after the text (pixels)."""
    image, base = glyphs(text, size, mono)
    h, w = image.shape
    left = int(round(x - {"left": 0.0, "center": w / 2.0, "right": float(w)}[align]))
    top = int(round(baseline)) - base
    _blit(canvas, image, left, top, color)
    return left + w


def _blit(canvas: np.ndarray, image: np.ndarray, left: int, top: int, color: np.ndarray) -> None:
    h, w = image.shape
    H, W = canvas.shape[:2]
    r0, r1, c0, c1 = max(top, 0), min(top + h, H), max(left, 0), min(left + w, W)
    if r1 > r0 and c1 > c0:
        _blend(canvas[r0:r1, c0:c1], image[r0 - top : r1 - top, c0 - left : c1 - left], color)


def draw_mono(
    canvas: np.ndarray,
    text: str,
    x: float,
    baseline: float,
    size: float,
    colors: np.ndarray | list[np.ndarray],
    align: str = "left",
) -> float:
    """Monospace ``text`` composed from cached characters (new strings every frame cost no font rendering);
    ``colors`` is one colour or one per character. Returns the x after the text [px]."""
    step = advance(size)
    x0 = x - {"left": 0.0, "center": len(text) * step / 2.0, "right": len(text) * step}[align]
    palette = colors if isinstance(colors, list) else [colors] * len(text)
    for k, (ch, color) in enumerate(zip(text, palette)):
        if ch != " ":
            image, base, bearing = mono_glyph(ch, size)
            _blit(canvas, image, int(round(x0 + k * step + bearing)), int(round(baseline)) - base, color)
    return x0 + len(text) * step
