"""The methods figure: gap to the truth against evaluations, one panel per problem, one line per method."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wormopt.model.gap import REACHED_WITHIN
from wormopt.report.figures import _save, plt
from wormopt.report.methods_table import SIMULATED_LABEL

FLOOR = 1e-4  # a gap of 0 (the truth itself) is drawn here, on a log axis
Curve = tuple[np.ndarray, np.ndarray]  # (evaluations (R,), gap (R,)) of one run's anytime rows


def on_grid(curve: Curve, grid: np.ndarray) -> np.ndarray:
    """A run's best-so-far gap at each evaluation count of ``grid`` (shape (G,)): the last row at or before it;
    NaN before its first row; after its last row the final value holds (the run ended with that answer)."""
    evaluations, gap = curve
    if len(evaluations) == 0:
        return np.full(len(grid), math.nan)
    at = np.searchsorted(evaluations, grid, side="right") - 1
    out = np.where(at >= 0, gap[np.clip(at, 0, None)], math.nan)
    return out.astype(float)


def bands(curves: list[Curve], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median, min and max over runs at each grid point (NaN where no run has an answer yet), each (G,)."""
    values = np.vstack([on_grid(c, grid) for c in curves])
    seen = ~np.all(np.isnan(values), axis=0)
    med, lo, hi = (np.full(len(grid), math.nan) for _ in range(3))
    med[seen] = np.nanmedian(values[:, seen], axis=0)
    lo[seen], hi[seen] = np.nanmin(values[:, seen], axis=0), np.nanmax(values[:, seen], axis=0)
    return med, lo, hi


def gap_curves(curves: dict[str, dict[str, list[Curve]]], path: Path) -> Path:
    """``curves``: ``{problem: {method: [run curves]}}`` as :func:`wormopt.report.methods_table.summarize` gives them.
    x: evaluations (log); y: gap ``1 - v / v_truth`` (log, floored at :data:`FLOOR`); line = median over seeds,
    band = min..max over seeds."""
    problems = list(curves)
    # one colour per method in every panel; a second reading of a method's runs (PPO's best simulated) is its
    # method's colour, dashed
    methods = sorted({m.removesuffix(SIMULATED_LABEL) for per in curves.values() for m in per})
    index = {m: i for i, m in enumerate(methods)}
    # matplotlib's 10 cycle colours while they suffice, else tab20's 20 (the classical baselines make 12 methods)
    palette = [f"C{i}" for i in range(10)] if len(methods) <= 10 else [plt.get_cmap("tab20")(i) for i in range(20)]
    colour = {m: palette[index[m.removesuffix(SIMULATED_LABEL)] % len(palette)] for per in curves.values() for m in per}
    cols = min(3, len(problems))
    rows = math.ceil(len(problems) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False)
    for ax, problem in zip(axes.flat, problems):
        runs = [c for method in curves[problem].values() for c in method if len(c[0])]
        top = max((float(c[0].max()) for c in runs), default=1.0)
        grid = np.unique(np.round(np.geomspace(1, max(top, 1.0), 300)))
        drawn = 0
        for method, mine in curves[problem].items():
            mine = [(e, np.clip(g, FLOOR, None)) for e, g in mine if len(e) and np.isfinite(g).any()]
            if not mine:  # no answer yet, or no relative gap (a truth at or below zero)
                continue
            drawn += 1
            med, lo, hi = bands(mine, grid)
            ls = "--" if method.endswith(SIMULATED_LABEL) else "-"
            ax.step(grid, med, where="post", label=method, lw=1.4, color=colour[method], ls=ls)
            ax.fill_between(grid, lo, hi, step="post", alpha=0.15, color=colour[method], lw=0)
        ax.set(title=problem, xlabel="evaluations", ylabel="gap to the truth")
        if not drawn:
            ax.text(0.5, 0.5, "no relative gap\n(truth <= 0 m/s)", ha="center", va="center", transform=ax.transAxes)
            continue
        ax.axhline(REACHED_WITHIN, color="k", lw=0.6, ls=":")
        ax.set(xscale="log", yscale="log")
        ax.set_ylim(FLOOR / 1.5, 1.5)
        ax.legend(fontsize=7, loc="lower left")
    for ax in list(axes.flat)[len(problems) :]:
        ax.set_visible(False)
    fig.suptitle(
        "Best-so-far gap against evaluations: median over the seeds with an answer so far, band min..max over"
        f" them (a run's last answer holds after it ends); gap 0 drawn at {FLOOR:g}, dotted line 1 %",
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, path)
