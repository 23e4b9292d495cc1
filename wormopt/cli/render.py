"""Terminal output of the commands' results (rich tables)."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

console = Console()


def oracle(result: dict) -> None:
    table = Table(title=f"Oracle, {result['constraint']}: best configuration per number of actuators "
                        f"({result['n_configs']} configurations, {result['wall_s']:.2f} s)")
    for col in ("actuators", "configuration", "velocity (m/s)", "drift (m/s)", "pattern"):
        table.add_column(col, justify="right" if col != "pattern" else "left")
    for row in result["best_per_budget"]:
        table.add_row(str(row["n_active"]), row["config"], f"{row['velocity_mps']:.4f}", f"{row['drift']:.1e}", row["pattern"])
    console.print(table)
    console.print(f"optimum {result['oracle_config']} at {result['oracle_velocity_mps']:.4f} m/s; "
                  f"all rows in {result['run_dir']}/oracle.csv")


def simulate(result: dict) -> None:
    console.print(f"{result['config']}  velocity {result['velocity_mps']:.4f} m/s  drift {result['drift']:.1e} m/s  "
                  f"({result['pattern']})")
    console.print(f"trajectory: {result['run_dir']}/{result['trajectory']} ({result['trajectory_messages']} messages)")
