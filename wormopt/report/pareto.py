"""The speed-energy front (docs/model.md §9) of every configuration a constraint allows, and Table 3's energy columns.

For each constraint the report shows (every row of Table 3 and Table 4) the configurations it allows are taken
from the answer keys (the oracle store's tables) of the runs' shared physics: the full 2^N table when N is
small (every budget and, with ``dynamics.masked_as=inactive``, every mask are subsets of it: a masked segment
is simulated exactly as an idle one), else the constraint's own table. The front maximises the velocity
v [m/s] and minimises the mean positive actuator power P+ [W]: a configuration is on it unless another one
is at least as fast with at most its power and better in one of them. Configurations with equal (v, P+) are all kept.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from wormopt.config.enumeration import DEFAULT_LIMIT  # noqa: E402
from wormopt.model.constraint import Constraint  # noqa: E402
from wormopt.model.params import WormModel  # noqa: E402
from wormopt.record.files import write_atomic  # noqa: E402
from wormopt.report import study  # noqa: E402
from wormopt.simulator.answer import answer_key  # noqa: E402
from wormopt.simulator.oracle import OracleTable  # noqa: E402
from wormopt.simulator.store import OracleStore  # noqa: E402

FRONT_COLUMNS = ["constraint", "config", "n_active", "velocity_mps", "power_w", "cost_of_transport"]
# Table 3 gains, per row: the fastest configuration's (the oracle's) power and COT, and the cheapest per metre
# (lowest COT among the configurations that advance) with its velocity, power and COT
ENERGY_COLUMNS = [
    "oracle_power_w",
    "oracle_cost_of_transport",
    "cheapest_config",
    "cheapest_velocity_mps",
    "cheapest_power_w",
    "cheapest_cost_of_transport",
]
FULL_LIMIT = 1 << 12  # up to N = 12 one 2^N table serves every constraint
FIGSIZE, DPI = (8.0, 5.5), 100  # pareto.png is 800 x 550 pixels


def nondominated(velocity: np.ndarray, power: np.ndarray) -> np.ndarray:
    """(R,) bool: on the front maximising ``velocity`` [m/s] and minimising ``power`` [W] (both (R,)); points with
    equal (v, P) are all on it or all off it. One sweep in order of rising power (ties: fastest first)."""
    order = np.lexsort((-velocity, power))
    on = np.zeros(len(velocity), dtype=bool)
    best_v, best_p = -np.inf, np.nan
    for i in order:
        if velocity[i] > best_v:
            on[i], best_v, best_p = True, velocity[i], power[i]
        elif velocity[i] == best_v and power[i] == best_p:  # the same point twice: dominated by neither
            on[i] = True
    return on


def subset(table: OracleTable, constraint: Constraint) -> OracleTable:
    """The rows of ``table`` that ``constraint`` allows (no masked segment active, the budget's count), in the
    table's order."""
    active = table.config.active()
    keep = ~active[:, [s - 1 for s in sorted(constraint.masked)]].any(axis=1)
    if constraint.budget is not None:
        keep &= table.n_active == constraint.budget
    return table.take(np.flatnonzero(keep))


def row_constraint(row: pd.Series, n: int) -> Constraint:
    """The constraint of a Table 3 or 4 row (its ``budget`` and ``masked``)."""
    budget = row["budget"]
    return Constraint(n, None if pd.isna(budget) else int(budget), frozenset(row["masked"]))


def constraint_tables(
    model: WormModel, constraints: list[Constraint], store: OracleStore | None = None, limit: int = DEFAULT_LIMIT
) -> dict[str, OracleTable]:
    """Every configuration of each constraint, by its label, through the answer keys of ``store`` (enumerated
    and stored within ``limit``). Constraints over the limit with nothing stored are left out."""
    n = model.n
    full = answer_key(model, Constraint(n), store, limit) if 2**n <= FULL_LIMIT else None
    tables: dict[str, OracleTable] = {}
    for c in constraints:
        if c.label in tables:
            continue
        if full is not None and (not c.masked or model.dynamics.masked_as == "inactive"):
            tables[c.label] = subset(full, c)
        elif (table := answer_key(model, c, store, limit)) is not None:
            tables[c.label] = table
    return tables


def tables_for(
    model: WormModel | None, tables: list[pd.DataFrame], store: OracleStore | None = None, limit: int = DEFAULT_LIMIT
) -> dict[str, OracleTable]:
    """:func:`constraint_tables` of the constraints of every row of ``tables`` (Table 3, Table 4) under the runs'
    shared physics ``model``; none where the runs' physics differ (``model`` None)."""
    if model is None:
        return {}
    constraints = [row_constraint(row, model.n) for table in tables for _, row in table.iterrows()]
    return constraint_tables(model, constraints, store, limit)


def front_rows(tables: dict[str, OracleTable]) -> pd.DataFrame:
    """The nondominated configurations of every constraint (FRONT_COLUMNS), by rising power per constraint."""
    parts = []
    for label, table in tables.items():
        on = nondominated(table.velocity_mps, table.power_w)
        frame = (
            table.take(np.flatnonzero(on))
            .to_frame()[FRONT_COLUMNS[1:]]
            .sort_values(["power_w", "velocity_mps"], kind="stable")
        )
        parts.append(frame.assign(constraint=label)[FRONT_COLUMNS])
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=FRONT_COLUMNS)


def cheapest(table: OracleTable) -> int | None:
    """Row of the lowest cost of transport among configurations that advance (ties: first), None if none does."""
    cot = np.where(table.velocity_mps > 0, table.cost_of_transport, np.nan)
    return None if np.isnan(cot).all() else int(np.nanargmin(cot))


def energy_cells(table: OracleTable | None, fastest: object) -> dict[str, object]:
    """ENERGY_COLUMNS of one Table 3 row: P+ and COT of its fastest configuration ``fastest``, and the cheapest
    per metre; NaN where there is no table (or the configuration is not in it)."""
    cells: dict[str, object] = dict.fromkeys(ENERGY_COLUMNS, np.nan)
    if table is None:
        return cells
    i = table.config.find(fastest) if isinstance(fastest, str) else -1  # one row looked up, no string per row
    if i >= 0:
        cells.update(oracle_power_w=float(table.power_w[i]), oracle_cost_of_transport=float(table.cost_of_transport[i]))
    j = cheapest(table)
    if j is not None:
        cells.update(
            cheapest_config=table.config[j],
            cheapest_velocity_mps=float(table.velocity_mps[j]),
            cheapest_power_w=float(table.power_w[j]),
            cheapest_cost_of_transport=float(table.cost_of_transport[j]),
        )
    return cells


def with_energy(table3: pd.DataFrame, tables: dict[str, OracleTable], n: int) -> pd.DataFrame:
    """Table 3 with ENERGY_COLUMNS after ``oracle_velocity_mps`` (NaN where a row's constraint has no table)."""
    cells = [energy_cells(tables.get(row_constraint(r, n).label), r["oracle_config"]) for _, r in table3.iterrows()]
    out = table3.copy()
    at = list(out.columns).index("oracle_velocity_mps") + 1
    for k, column in enumerate(ENERGY_COLUMNS):
        out.insert(at + k, column, [c[column] for c in cells])
    return out


def figure(tables: dict[str, OracleTable], table3: pd.DataFrame, path: Path) -> Path:
    """pareto.png: every configuration of the widest constraint (``full`` if shown) as a point coloured by its
    number of actuators, its front as a line and each budget's front as a thin line of the budget's colour; the
    runs' learned configurations (Table 3's) and the study's (full activation is its one explicit
    configuration; its other rows give a velocity only, drawn as a tick on the right) marked."""
    fig, ax = plt.subplots(figsize=FIGSIZE)
    widest = tables.get("full") or max(tables.values(), key=len)
    n = widest.config.n_segments
    cmap = plt.get_cmap("viridis", n + 1)
    points = ax.scatter(
        widest.power_w, widest.velocity_mps, c=widest.n_active, cmap=cmap, vmin=-0.5, vmax=n + 0.5, s=9, alpha=0.6
    )
    fig.colorbar(points, ax=ax, label="active actuators", ticks=range(n + 1))
    for label, table in tables.items():
        on = nondominated(table.velocity_mps, table.power_w)
        order = np.argsort(table.power_w[on], kind="stable")
        p, v = table.power_w[on][order], table.velocity_mps[on][order]
        if table is widest:
            ax.plot(p, v, "k-", lw=1.6, label=f"front, {label}", zorder=3)
        elif label.startswith("budget=") and "mask" not in label:
            ax.plot(p, v, "-", lw=0.8, color=cmap(int(label.split("=")[1])), zorder=2)
    # the marked configurations' rows, looked up (the widest table may be a constraint's own, of any size)
    marked = [c for c in table3.get("learned_config", pd.Series(dtype=object)) if isinstance(c, str)]
    learned = [i for i in map(widest.config.find, marked) if i >= 0]
    if learned:
        ax.scatter(
            widest.power_w[learned],
            widest.velocity_mps[learned],
            marker="x",
            s=60,
            c="red",
            zorder=4,
            label="learned (runs)",
        )
    full_activation = widest.config.find("X" * n)
    if n == study.SEGMENTS and full_activation >= 0:
        ax.scatter(
            [widest.power_w[full_activation]],
            [widest.velocity_mps[full_activation]],
            marker="*",
            s=160,
            c="orange",
            edgecolors="k",
            zorder=5,
            label="study: full activation",
        )
    for k, (_, v) in study.TABLE3.items():
        if n == study.SEGMENTS and k < n:
            ax.axhline(v, xmin=0.97, xmax=1.0, color=cmap(k), lw=2)
    ax.set_xlabel("mean positive actuator power P+ (W)")
    ax.set_ylabel("steady-state velocity (m/s)")
    ax.set_title("Speed-energy front (ticks at right: the study's velocities per budget)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    plt.close(fig)
    return write_atomic(path, buffer.getvalue())


def write(tables: dict[str, OracleTable], table3: pd.DataFrame, out: Path, draw: bool = True) -> list[Path]:
    """pareto.csv (the front rows, FRONT_COLUMNS) and (with ``draw``) pareto.png; nothing without tables."""
    if not tables:
        return []
    csv = write_atomic(out / "pareto.csv", front_rows(tables).to_csv(index=False))
    return [csv, figure(tables, table3, out / "pareto.png")] if draw else [csv]
