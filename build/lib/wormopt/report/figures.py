"""The report's figures (PNG): velocity against budget, the segment-by-budget map, training curves."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from wormopt.mcap import read_messages  # noqa: E402
from wormopt.record.files import write_atomic  # noqa: E402


def _save(fig: plt.Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return write_atomic(path, buffer.getvalue())


def velocity_vs_budget(table3: pd.DataFrame, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ran = table3.dropna(subset=["rl_velocity_mps"])
    ax.errorbar(
        ran["actuators"],
        ran["rl_velocity_mps"],
        yerr=ran["rl_velocity_ci95_mps"].fillna(0),
        fmt="o-",
        capsize=3,
        label="RL (mean of seeds, 95 %)",
    )
    oracle = table3.dropna(subset=["oracle_velocity_mps"])
    ax.plot(oracle["actuators"], oracle["oracle_velocity_mps"], "k--", marker="x", label="oracle (exhaustive)")
    paper = table3.dropna(subset=["study_velocity_mps"])
    ax.plot(paper["actuators"], paper["study_velocity_mps"], "s", color="tab:red", label="study (Table 3)")
    ax.set(
        xlabel="active actuators",
        ylabel="steady-state velocity (m/s)",
        xticks=range(1, 12),
        title="Best velocity per number of actuators",
    )
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def budget_map(runs: pd.DataFrame, n_segments: int, path: Path) -> Path:
    """Fraction of seeds that activate each segment, per budget (full actuation as N)."""
    unmasked = runs[runs["masked"].map(len) == 0]
    budgets = sorted(unmasked["budget"].fillna(n_segments).astype(int).unique())
    grid = np.full((len(budgets), n_segments), np.nan)
    for r, k in enumerate(budgets):
        group = unmasked[unmasked["budget"].fillna(n_segments).astype(int) == k]
        grid[r] = np.mean([[c == "X" for c in cfg] for cfg in group["config"]], axis=0)
    fig, ax = plt.subplots(figsize=(6.4, 0.35 * len(budgets) + 1.5))
    image = ax.imshow(grid, cmap="Oranges", vmin=0, vmax=1, aspect="auto")
    ax.set(
        xticks=range(n_segments),
        xticklabels=range(1, n_segments + 1),
        yticks=range(len(budgets)),
        yticklabels=budgets,
        xlabel="segment (1 = head)",
        ylabel="active actuators",
        title="Learned configurations (fraction of seeds)",
    )
    fig.colorbar(image, ax=ax, fraction=0.04)
    return _save(fig, path)


def training_curves(runs: pd.DataFrame, path: Path) -> Path:
    """Per constraint: the deterministic policy's velocity after each update, one line per seed.
    Panels go budgets first, then masks, and lines by seed, so the figure does not depend on which
    parallel job finished first."""
    firsts = runs.drop_duplicates("constraint").itertuples()
    labels = [
        r.constraint
        for r in sorted(
            firsts,
            key=lambda r: (pd.isna(r.budget), 0 if pd.isna(r.budget) else int(r.budget), len(r.masked), r.masked),
        )
    ]
    cols = min(4, len(labels))
    rows = -(-len(labels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), squeeze=False, sharex=True)
    for ax, label in zip(axes.flat, labels):
        group = runs[runs["constraint"] == label].sort_values("seed")
        for _, run in group.iterrows():
            log = Path(run["run_dir"]) / "training.mcap"
            evals = read_messages(log, "/train/eval") if log.is_file() else []
            if evals:
                ax.plot(
                    [m["timesteps"] for _, _, m in evals],
                    [m["velocity_mps"] for _, _, m in evals],
                    lw=1,
                    label=f"seed {run['seed']}",
                )
        ax.axhline(group["oracle_velocity_mps"].iloc[0], color="k", ls="--", lw=0.8)
        ax.set_title(label, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(labels) :]:
        ax.axis("off")
    fig.supxlabel("timesteps")
    fig.supylabel("velocity of the learned configuration (m/s)")
    return _save(fig, path)
