"""What a calibration writes: fitted.yaml, residuals.csv, residuals.md, residuals.png (all atomic, 0644)."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import yaml

from wormopt.calibrate.parameters import nested
from wormopt.record.files import write_atomic

CSV_COLUMNS = [
    "constraint",
    "target_velocity_mps",
    "model_velocity_mps",
    "model_config",
    "rel_error",
    "target_pattern",
    "model_pattern",
    "pattern_match",
]


def overrides(point: dict[str, Any]) -> list[str]:
    """The fitted values as command-line overrides, floats in their exact shortest repr."""
    return [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in point.items()]


def fitted_yaml(point: dict[str, Any], target: str, loss: float) -> str:
    """A nested config of the fitted keys (:func:`config_yaml`)."""
    return config_yaml(point, f"wormopt calibrate target={target}: loss {loss:.6g} (weighted squared relative error)")


def config_yaml(point: dict[str, Any], title: str) -> str:
    """A nested config of a point's dotted keys, titled, with the same as overrides in a comment.
    ``# @package _global_`` (Hydra reads it only as the first line) lets it serve as a preset in any group folder
    of ``conf/`` (``conf/fitted/NAME.yaml`` -> ``+fitted=NAME``)."""
    head = f"# @package _global_\n# {title}\n# as overrides: {' '.join(overrides(point))}\n"
    return head + yaml.safe_dump(nested(point), sort_keys=False)


def residuals_csv(rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in rows:
        match = "" if r["pattern_match"] is None else str(r["pattern_match"]).lower()
        writer.writerow(
            [
                r["constraint"],
                repr(r["target_velocity_mps"]),
                repr(r["model_velocity_mps"]),
                r["model_config"],
                repr(r["rel_error"]),
                r["target_pattern"] or "",
                r["model_pattern"],
                match,
            ]
        )
    return out.getvalue()


def residuals_md(rows: list[dict], point: dict[str, Any], loss: float, start_loss: float) -> str:
    fitted = ", ".join(f"`{o}`" for o in overrides(point))
    lines = [
        f"Fitted {fitted}: loss {loss:.4g} (start {start_loss:.4g}), the weighted sum of squared relative errors.",
        "",
        "| constraint | target v (m/s) | model v (m/s) | model config | rel. error | target pattern | model pattern "
        "| pattern match |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        match = "" if r["pattern_match"] is None else ("yes" if r["pattern_match"] else f"no ({r['target_side']}?)")
        lines.append(
            f"| {r['constraint']} | {r['target_velocity_mps']:.4f} | {r['model_velocity_mps']:.4f} "
            f"| `{r['model_config']}` | {r['rel_error']:+.1%} | {r['target_pattern'] or ''} | {r['model_pattern']} "
            f"| {match} |"
        )
    return "\n".join(lines) + "\n"


def residuals_png(rows: list[dict], start_rows: list[dict], path: Path) -> None:
    """Grouped bars per constraint: target, the starting model and the fitted model [m/s]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(rows) + 2), 4.0))
    series = [
        ("target", [r["target_velocity_mps"] for r in rows]),
        ("start model", [r["model_velocity_mps"] for r in start_rows]),
        ("fitted model", [r["model_velocity_mps"] for r in rows]),
    ]
    for i, (name, values) in enumerate(series):
        ax.bar(x + (i - 1) * 0.27, values, width=0.27, label=name)
    ax.set_xticks(x, [r["constraint"] for r in rows], rotation=30, ha="right")
    ax.set_ylabel("steady-state velocity (m/s)")
    ax.axhline(0.0, color="black", linewidth=0.6)
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def write_all(run_dir: Path, result: dict) -> None:
    run_dir = Path(run_dir)
    point, rows = result["point"], result["rows"]
    write_atomic(run_dir / "fitted.yaml", fitted_yaml(point, result["target"], result["loss"]))
    write_atomic(run_dir / "residuals.csv", residuals_csv(rows))
    write_atomic(run_dir / "residuals.md", residuals_md(rows, point, result["loss"], result["start_loss"]))
    residuals_png(rows, result["start_rows"], run_dir / "residuals.png")
