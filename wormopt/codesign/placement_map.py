"""placement_map.png: over two free keys (the grid's first two), which placement is best in each cell of one
budget, a phase diagram of designs (docs/codesign.md)."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

from wormopt.record.files import write_atomic


def placement_map(rows: list[dict[str, Any]], keys: tuple[str, str], budget: int, path: Path) -> Path:
    """Cells of the grid ``rows`` (:func:`wormopt.codesign.grid.truth`) of ``budget`` actuators over ``keys``, each
    coloured and numbered by its best placement (the legend names them, most cells first; colours repeat past 20, the
    numbers do not); other free keys must be single-valued."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    mine = [r for r in rows if r["n_active"] == budget]
    xs, ys = sorted({r[keys[0]] for r in mine}), sorted({r[keys[1]] for r in mine})
    counts: dict[str, int] = {}
    for r in mine:
        counts[r["config"]] = counts.get(r["config"], 0) + 1
    configs = sorted(counts, key=lambda c: (-counts[c], c))
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in mine:
        grid[ys.index(r[keys[1]]), xs.index(r[keys[0]])] = configs.index(r["config"])
    cmap = plt.get_cmap("tab20", min(max(len(configs), 1), 20))
    columns = 1 if len(configs) <= 20 else 2  # the legend beside the map, every placement in it
    fig, ax = plt.subplots(figsize=(8.0, max(5.0, 0.17 * math.ceil(len(configs) / columns) + 1.0)))
    colour = np.where(np.isnan(grid), np.nan, grid % 20)
    ax.pcolormesh(_edges(xs), _edges(ys), colour, cmap=cmap, vmin=-0.5, vmax=cmap.N - 0.5, shading="flat")
    for r in mine:
        ax.text(r[keys[0]], r[keys[1]], str(configs.index(r["config"]) + 1), ha="center", va="center", fontsize=7)
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i % 20)) for i in range(len(configs))]
    labels = [f"{i + 1:>2} {c}" for i, c in enumerate(configs)]
    legend = ax.legend(
        handles,
        labels,
        title=f"best of {budget}",
        fontsize=7,
        loc="center left",
        bbox_to_anchor=(1.01, 0.5),
        ncol=columns,
    )
    plt.setp(legend.get_texts(), family="monospace")
    ax.set_xlabel(keys[0])
    ax.set_ylabel(keys[1])
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")  # the legend outside the axes included
    plt.close(fig)
    return write_atomic(path, buf.getvalue())


def _edges(values: list[float]) -> Any:
    """Cell edges around sorted centres (half a step beyond each end; a single centre gets a unit cell)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
