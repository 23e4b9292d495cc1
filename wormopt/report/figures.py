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
from wormopt.report import grouping  # noqa: E402


def _save(fig: plt.Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return write_atomic(path, buffer.getvalue())


def _labels(table: pd.DataFrame) -> list[str]:
    """The setting groups of a table that ran, in setting order ("" when all runs share one)."""
    ran = table.dropna(subset=["learned_config"]).drop_duplicates("setting_label")
    ordered = sorted(zip(ran["order"], ran["setting_label"]), key=lambda p: p[0])
    return [label for _, label in ordered]


def velocity_vs_budget(table3: pd.DataFrame, path: Path) -> Path:
    """RL mean velocity against actuators, a series per setting group, with the oracle and the study.
    ``table3``: :func:`aggregate.table3` with the oracle filled in."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ran = table3.dropna(subset=["rl_velocity_mps"])
    labels = _labels(table3)
    colors = {}
    for label in labels:
        group = ran[ran["setting_label"] == label]
        bars = ax.errorbar(
            group["actuators"],
            group["rl_velocity_mps"],
            yerr=group["rl_velocity_ci95_mps"].astype(float).fillna(0),
            fmt="o-",
            capsize=3,
            label="RL (mean of seeds, 95 %)" if not label else f"RL, {label}",
        )
        colors[label] = bars.lines[0].get_color()
    oracle = table3.dropna(subset=["oracle_velocity_mps"])
    points = oracle.drop_duplicates(["actuators", "oracle_velocity_mps"])
    if points["actuators"].is_unique:  # the groups share their physics: one oracle
        ax.plot(points["actuators"], points["oracle_velocity_mps"], "k--", marker="x", label="oracle (exhaustive)")
    else:
        for label in labels:
            group = oracle[oracle["setting_label"] == label]
            ax.plot(
                group["actuators"], group["oracle_velocity_mps"], "--", marker="x", color=colors[label], lw=0.8,
                label=f"oracle, {label}",
            )  # fmt: skip
    paper = table3.dropna(subset=["study_velocity_mps"]).drop_duplicates("actuators")
    ax.plot(paper["actuators"], paper["study_velocity_mps"], "s", color="tab:red", label="study (Table 3)")
    ax.set(
        xlabel="active actuators",
        ylabel="steady-state velocity (m/s)",
        xticks=range(1, 12),
        title="Best velocity per number of actuators",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small" if len(labels) > 1 else None)
    return _save(fig, path)


def _run_labels(runs: pd.DataFrame, keys: list[str]) -> pd.Series:
    return pd.Series([grouping.label(s, keys) for s in runs["setting"]], index=runs.index)


def budget_map(summary: pd.DataFrame, runs: pd.DataFrame, n_segments: int, keys: list[str], path: Path) -> Path:
    """Fraction of runs that activate each segment, per budget (full actuation and budget N as N),
    a panel per setting group (in setting order)."""
    unmasked = runs[runs["masked"].map(len) == 0]
    actuators = unmasked["budget"].astype("Float64").fillna(n_segments).astype(int)
    group_of = _run_labels(unmasked, keys)
    labels = [label for label in _labels(summary) if (group_of == label).any()] or [""]
    grids = []
    for label in labels:
        budgets = sorted(actuators[group_of == label].unique())
        grid = np.full((max(len(budgets), 1), n_segments), np.nan)
        for r, k in enumerate(budgets):
            group = unmasked[(actuators == k) & (group_of == label)]
            grid[r] = np.mean([[c == "X" for c in cfg] for cfg in group["config"]], axis=0)
        grids.append((label, budgets, grid))
    heights = [len(g) for _, _, g in grids]
    fig, axes = plt.subplots(
        len(grids),
        1,
        figsize=(6.4, 0.35 * sum(heights) + 1.5 + 0.4 * (len(grids) - 1)),
        squeeze=False,
        sharex=True,
        gridspec_kw={"height_ratios": heights},
    )
    for ax, (label, budgets, grid) in zip(axes[:, 0], grids):
        image = ax.imshow(grid, cmap="Oranges", vmin=0, vmax=1, aspect="auto")
        ax.set(
            xticks=range(n_segments),
            xticklabels=range(1, n_segments + 1),
            yticks=range(len(budgets)),
            yticklabels=budgets,
            ylabel="active actuators",
            title=label or "Learned configurations (fraction of seeds)",
        )
    if len(grids) > 1:
        fig.suptitle("Learned configurations (fraction of runs)")
    axes[-1, 0].set_xlabel("segment (1 = head)")
    fig.colorbar(image, ax=axes[0, 0] if len(grids) == 1 else list(axes[:, 0]), fraction=0.04)
    return _save(fig, path)


def training_curves(summary: pd.DataFrame, runs: pd.DataFrame, keys: list[str], path: Path) -> Path:
    """Per (constraint, setting group): the deterministic policy's velocity after each update, one
    line per run. Panels go as the summary's rows (budgets, then masks, then settings) and lines by
    seed, so the figure does not depend on which parallel job finished first."""
    group_of = _run_labels(runs, keys)
    panels = list(zip(summary["constraint"], summary["setting_label"]))
    cols = min(4, len(panels))
    rows = -(-len(panels) // cols)
    height = 2.4 if not keys else 2.8  # room for the setting's line in each panel title
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, height * rows), squeeze=False, sharex=True)
    for ax, (constraint, label) in zip(axes.flat, panels):
        group = runs[(runs["constraint"] == constraint) & (group_of == label)]
        group = group.sort_values(["seed", "run_dir"], kind="stable")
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
        ax.set_title(constraint if not label else f"{constraint}\n{label}", fontsize=9 if not label else 7)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    fig.supxlabel("timesteps")
    fig.supylabel("velocity of the learned configuration (m/s)")
    return _save(fig, path)
