"""One frame of the crawling worm, drawn into an RGB array.

Side view at true aspect ratio: the ground, each segment as a box between its two masses (width = its length
``l_j``, height = ``REST_HEIGHT_L0 * L0 * S_j``, standing on the ground), active segments orange and idle ones
grey, each mass as a joint line (a black pin into the ground while it is anchored by static friction), a ruler in
centimetres measured from the head's initial position, and the time. The camera follows the worm: it keeps the
centroid, smoothed over about one gait period, at the centre of the frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wormopt.model import configuration
from wormopt.simulator.engine import Trajectory
from wormopt.viz import raster

REST_HEIGHT_L0 = 0.8  # drawn height of a segment at rest (S = 1), in units of L0: the model has S, not a radius
VIEW_BODY_LENGTHS = 1.6  # width of the view, in body lengths N L0
TOP_ROOM = 55  # pixels kept free for the top line of text (at BASE_HEIGHT)
BASE_HEIGHT = 240  # the layout below is in pixels of a frame this tall; other heights scale it

BACKGROUND = raster.rgb("white")
ACTIVE = raster.rgb("#e8772e")
ACTIVE_EDGE = raster.rgb("#a84d12")
IDLE = raster.rgb("#bdbdbd")
IDLE_EDGE = raster.rgb("#6f6f6f")
MASKED = raster.rgb("#9a9a9a")  # unavailable segments: darker, hatched
MASKED_EDGE = raster.rgb("#4a4a4a")
JOINT = raster.rgb("#4d4d4d")
ANCHOR = raster.rgb("black")
GROUND = raster.rgb("#e9e4d6")
GROUND_LINE = raster.rgb("#6b6357")
INK = raster.rgb("#262626")
FAINT = raster.rgb("#6e6e6e")


@dataclass(frozen=True)
class Layout:
    """Pixel geometry of a frame (width x height) for a worm of N segments of rest length L0 [m]."""

    width: int
    height: int
    px_per_m: float
    L0: float

    @property
    def s(self) -> float:
        """Scale of the fixed pixel sizes (fonts, lines) relative to a BASE_HEIGHT frame."""
        return self.height / BASE_HEIGHT

    @property
    def ground_y(self) -> float:
        """Row of the ground surface: segments stand on it."""
        return 140.0 * self.s

    @property
    def view_m(self) -> float:
        """Width of the view [m]."""
        return self.width / self.px_per_m

    def px(self, x: np.ndarray | float, left: float) -> np.ndarray:
        """Column of world position ``x`` [m] when the view starts at ``left`` [m]."""
        return (np.asarray(x, dtype=np.float64) - left) * self.px_per_m

    def box_height(self, S: np.ndarray | float) -> np.ndarray:
        """Drawn height [px] of a segment of radial factor ``S``."""
        return REST_HEIGHT_L0 * self.L0 * np.asarray(S, dtype=np.float64) * self.px_per_m


def layout(n_segments: int, L0: float, width: int = 960, height: int = 240, max_S: float = 1.6) -> Layout:
    """The layout of a ``width`` x ``height`` frame whose view spans VIEW_BODY_LENGTHS body lengths, or more if
    a segment of radial factor ``max_S`` would not fit between the ground and the top line of text."""
    lay = Layout(width, height, width / (VIEW_BODY_LENGTHS * n_segments * L0), L0)
    room = lay.ground_y - TOP_ROOM * lay.s
    return Layout(width, height, min(lay.px_per_m, room / (REST_HEIGHT_L0 * L0 * max_S)), L0)


def camera(traj: Trajectory, view_m: float, window_s: float) -> np.ndarray:
    """Left edge of the view [m] per sample, (R,): the centroid averaged over a centred window of ``window_s``
    seconds (narrower near the ends, to stay centred), so the gait's back-and-forth shows against a steadily
    scrolling ruler."""
    xc = traj.x.mean(axis=1)
    R = xc.size
    if R > 1:
        half = max(0, int(round(window_s / (traj.time[1] - traj.time[0]) / 2.0)))
    else:
        half = 0
    csum = np.concatenate([[0.0], np.cumsum(xc)])
    r = np.arange(R)
    reach = np.minimum(half, np.minimum(r, R - 1 - r))  # symmetric near the ends too: no lag at start or end
    lo, hi = r - reach, r + reach + 1
    return (csum[hi] - csum[lo]) / (hi - lo) - view_m / 2.0


@dataclass(frozen=True)
class Backdrop:
    """What each frame starts from: ``base`` (H, W, 3) uint8, the fixed text (configuration, legend), and
    ``strip`` (h, Ws, 3) uint8, the ground and ruler band from ``strip_left`` [m] over the whole path, which a frame
    copies at its camera position into rows ``band_top`` .. ``band_top + h``."""

    base: np.ndarray
    strip: np.ndarray
    strip_left: float
    band_top: int
    kinds: np.ndarray  # (N,) 0 idle, 1 active, 2 masked


STYLES = ((IDLE, IDLE_EDGE, "idle"), (ACTIVE, ACTIVE_EDGE, "active"), (MASKED, MASKED_EDGE, "masked"))


def _box(canvas: np.ndarray, x0: float, x1: float, y0: float, y1: float, kind: int, s: float) -> None:
    fill, edge, _ = STYLES[kind]
    raster.fill_rect(canvas, x0, x1, y0, y1, fill)
    if kind == 2:
        raster.hatch(canvas, x0, x1, y0, y1, edge, period=7 * s, width=1.5 * s)
    raster.fill_rect(canvas, x0, x1, y0, y0 + 1.5 * s, edge)


def backdrop(lay: Layout, active: np.ndarray, x_lo: float, x_hi: float, masked: np.ndarray | None = None) -> Backdrop:
    """The backdrop of frames whose views lie within [x_lo, x_hi] [m]; ``masked`` (N,) bool marks unavailable
    segments, drawn hatched."""
    s = lay.s
    kinds = np.asarray(active, dtype=bool).astype(np.int64)
    if masked is not None:
        kinds[np.asarray(masked, dtype=bool)] = 2
    base = raster.blank(lay.height, lay.width, BACKGROUND)
    cfg = configuration.format(active)
    colors = [ACTIVE_EDGE if k == 1 else FAINT for k in kinds]  # one colour per segment, head first
    raster.draw_mono(base, cfg, lay.width / 2.0, 28 * s, 17 * s, colors, align="center")
    y, size, x = 224 * s, 13 * s, 12 * s
    for kind in (1, 0, 2) if (kinds == 2).any() else (1, 0):
        _box(base, x, x + 18 * s, y - 10 * s, y, kind, s)
        x = raster.draw_text(base, STYLES[kind][2], x + 24 * s, y, size, INK) + 16 * s
    raster.fill_rect(base, x + 6 * s, x + 9 * s, y - 12 * s, y + 2 * s, ANCHOR)
    x = raster.draw_text(base, "anchored mass (static friction)", x + 16 * s, y, size, INK)
    raster.draw_text(base, "ruler: cm from the head's start", lay.width - 12 * s, y, size, FAINT, align="right")
    band_top = int(lay.ground_y)
    strip_left = x_lo - 0.05  # margins: labels of ticks just outside a view reach into it
    strip = _ruler(lay, strip_left, x_hi + 0.05, lay.ground_y - band_top)
    return Backdrop(base, strip, strip_left, band_top, kinds)


def _ruler(lay: Layout, x_lo: float, x_hi: float, ground: float) -> np.ndarray:
    """The ground (its surface at row ``ground``) and a ruler in cm below it, for world x in [x_lo, x_hi]."""
    s = lay.s
    strip = raster.blank(int(round(45 * s)), int(np.ceil((x_hi - x_lo) * lay.px_per_m)) + 2, BACKGROUND)
    width = strip.shape[1]
    raster.fill_rect(strip, 0, width, ground, ground + 10 * s, GROUND)
    raster.fill_rect(strip, 0, width, ground, ground + 1.5 * s, GROUND_LINE)
    top = ground + 10 * s
    raster.fill_rect(strip, 0, width, top, top + 1.0 * s, INK)
    cm = np.arange(np.floor(x_lo * 100.0), np.ceil(x_hi * 100.0) + 1).astype(np.int64)
    cols = lay.px(cm / 100.0, x_lo)
    for every, length in ((1, 5), (5, 8), (10, 12)):
        pick = cm % every == 0
        raster.ticks(strip, cols[pick], int(top), int(top + length * s), INK, width=max(1.0, s))
    for c, col in zip(cm[cm % 10 == 0], cols[cm % 10 == 0]):
        raster.draw_text(strip, f"{c:d}", col, top + 29 * s, 13 * s, INK, align="center")
    return strip


def draw_worm(canvas: np.ndarray, lay: Layout, left: float, x: np.ndarray, S: np.ndarray, kinds, stick) -> None:
    """Segments (N boxes) and masses (M joints) of one sample: x (M,) [m], S (N,), kinds (N,) (0 idle, 1 active,
    2 masked), stick (M,)."""
    s, gy = lay.s, lay.ground_y
    cols = lay.px(x, left)
    heights = lay.box_height(S)
    for j in range(S.size):  # segment j spans from mass j + 1 (its tail end) to mass j (its head end)
        _box(canvas, cols[j + 1], cols[j], gy - heights[j], gy, int(kinds[j]), s)
    joint = np.maximum(np.concatenate([heights[:1], heights]), np.concatenate([heights, heights[-1:]]))
    for i, col in enumerate(cols):
        if stick[i]:  # a pin into the ground: this mass carries the push of the others
            raster.fill_rect(canvas, col - 1.5 * s, col + 1.5 * s, gy - joint[i], gy + 6 * s, ANCHOR)
        else:
            raster.fill_rect(canvas, col - 0.75 * s, col + 0.75 * s, gy - joint[i], gy, JOINT)
    raster.draw_text(canvas, "head", cols[0], gy - joint[0] - 7 * s, 12 * s, FAINT, align="center")


def render(traj: Trajectory, r: int, lay: Layout, left: float, drop: Backdrop) -> np.ndarray:
    """Frame of sample ``r`` with the view's left edge at ``left`` [m] (within the backdrop's span); returns
    (H, W, 3) uint8."""
    canvas = drop.base.copy()
    s = lay.s
    band = slice(drop.band_top, drop.band_top + drop.strip.shape[0])
    canvas[band] = raster.shifted(drop.strip, (left - drop.strip_left) * lay.px_per_m, lay.width)
    draw_worm(canvas, lay, left, traj.x[r], traj.S[r], drop.kinds, traj.stick[r])
    y, size, gap = 28 * s, 17 * s, 5 * s
    x = raster.draw_text(canvas, "t =", 12 * s, y, size, INK) + gap  # labels in the text font, numbers monospace
    x = raster.draw_mono(canvas, f"{traj.time[r]:5.2f}", x, y, size, INK) + gap
    raster.draw_text(canvas, "s", x, y, size, INK)
    moved = (traj.x[r].mean() - traj.x[0].mean()) * 100.0
    right = lay.width - 12 * s - raster.text_width("cm", size)
    raster.draw_text(canvas, "cm", right, y, size, INK)
    number = f"{moved:+6.1f}"
    x = right - gap - len(number) * raster.advance(size)
    raster.draw_mono(canvas, number, x, y, size, INK)
    raster.draw_text(canvas, "centroid", x - gap, y, size, INK, align="right")
    return canvas
