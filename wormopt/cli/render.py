"""Terminal output of the commands' results (rich tables)."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from wormopt.model.objective import Objective
from wormopt.record.record import RunRecord

console = Console()


def oracle(record: RunRecord) -> None:
    result = record.to_json()  # the flat view, as result.json has it
    part = f"shard {result['shard']} of {result['shards']}, " if "shard" in result else ""
    source = "read from the store" if result.get("from_store") else f"{result['wall_s']:.2f} s"
    # the rows are ranked by an energy objective, not by velocity (study and speed rank the fastest first)
    name = result.get("objective")
    ranked_by = name if name is not None and not Objective(name=name).ranks_velocity else None
    table = Table(
        title=f"Oracle, {result['constraint']}: best configuration per number of actuators"
        f"{f' by {ranked_by}' if ranked_by else ''} ({part}{result['n_configs']} configurations, {source})"
    )
    for col in ("actuators", "configuration", "velocity (m/s)", "drift (m/s)", "pattern"):
        table.add_column(col, justify="right" if col != "pattern" else "left")
    for row in result["best_per_budget"]:
        table.add_row(
            str(row["n_active"]), row["config"], f"{row['velocity_mps']:.4f}", f"{row['drift']:.1e}", row["pattern"]
        )
    console.print(table)
    if "shard" in result:
        console.print(f"shard stored in {result['stored']}; merge the shards with oracle.shards={result['shards']}")
        return
    console.print(
        f"optimum {result['oracle_config']} at {result['oracle_velocity_mps']:.4f} m/s; "
        f"all rows in {result['run_dir']}/oracle.csv"
    )
    if ranked_by:
        console.print(
            f"best by {ranked_by}: {result['objective_config']} at "
            f"{result['objective_velocity_mps']:.4f} m/s, score {result['objective_score']:.4g}"
        )


def simulate(record: RunRecord) -> None:
    result = record.to_json()  # the flat view, as result.json has it
    console.print(
        f"{result['config']}  velocity {result['velocity_mps']:.4f} m/s  drift {result['drift']:.1e} m/s  "
        f"({result['pattern']})"
    )
    cot = result["cost_of_transport"]
    console.print(
        f"power P+ {result['power_w']:.3f} W, |P| {result['abs_power_w']:.3f} W, cost of transport "
        + ("undefined (no advance)" if cot is None else f"{cot:.2f}")
    )
    console.print(f"trajectory: {result['run_dir']}/{result['trajectory']} ({result['trajectory_messages']} messages)")
    console.print("pictures: " + ", ".join(result["pictures"]))
    for warning in result["warnings"]:
        Console(stderr=True).print(f"wormopt: warning: {warning}")


def train(record: RunRecord) -> None:
    result = record.to_json()  # the flat view, as result.json has it
    if result["status"] != "done":
        console.print(
            f"{result['status']} at {result['timesteps']} timesteps; continue with: "
            f"wormopt train resume={result['run_dir']}"
        )
        return
    for row in result.get("per_budget") or [result]:  # one line, or one per budget of a multi-budget run
        label = f"budget={row['budget']}" if "per_budget" in result else result["constraint"]
        learned = f"{label}: learned {row['config']} {row['velocity_mps']:.4f} m/s; "
        if row["oracle_config"] is None:  # over oracle.limit with nothing stored
            console.print(learned + "oracle unknown (too many configurations to enumerate), gap unknown")
            continue
        mark = "reached" if row["reached_optimum"] else "MISSED"
        gap = "n/a" if row["gap"] is None else f"{row['gap']:.2%}"
        console.print(
            learned + f"oracle {row['oracle_config']} {row['oracle_velocity_mps']:.4f} m/s; gap {gap} ({mark})"
        )
    console.print(f"after {result['timesteps']} timesteps, {result['wall_s']:.1f} s; run: {result['run_dir']}")


def search(record: RunRecord) -> None:
    result = record.to_json()  # the flat view, as result.json has it
    if result.get("method") == "ppo" and "timesteps" in result:  # method=ppo trains
        train(record)
        return
    if result.get("command") == "oracle":  # method=exhaustive oracle.shards=n: the oracle's shard or merge
        oracle(record)
        return
    if result["status"] != "done":
        console.print(f"{result['status']}: a search is not resumed; run it again to start from zero")
        return
    found = "nothing allowed" if not result["config"] else f"{result['config']} {result['velocity_mps']:.4f} m/s"
    line = (
        f"{result['constraint']}, {result['method']} seed {result['seed']}: best {found} after "
        f"{result['evaluations']} of at most {result['max_evaluations']} evaluations ({result['cycles']} gait cycles, "
        f"{result['wall_s']:.1f} s, stop: {result['stop']})"
    )
    if result.get("oracle_config") is None:
        line += "; no oracle (too many configurations to enumerate)"
    else:
        gap = "n/a" if result["gap"] is None else f"{result['gap']:.2%}"
        mark = "reached" if result["reached_optimum"] else "MISSED"
        line += f"; oracle {result['oracle_config']} {result['oracle_velocity_mps']:.4f} m/s, gap {gap} ({mark})"
    console.print(line)
    console.print(f"run: {result['run_dir']}  (anytime.csv, search.mcap)")


def sweep(sweep_dir, rows: list[dict]) -> None:
    table = Table(title=f"sweep {sweep_dir}")
    for col in ("job", "overrides", "status", "configuration", "gap", "run directory"):
        table.add_column(col)
    for r in rows:
        gap = "" if r["gap"] is None else f"{r['gap']:.2%}"
        detail = r["config"] or r["error"] or ""
        status, resumed_at = r["status"], r.get("resumed_from_timestep")
        if resumed_at is not None:  # a resume, not a restart from zero ("resumed": a run outside the sweep)
            status = ("" if status == "resumed" else f"{status}, ") + f"resumed from timestep {resumed_at}"
        table.add_row(str(r["job"]), r["overrides"], status, detail, gap, r["run_dir"])
    console.print(table)
    counts = {s: sum(r["status"] == s for r in rows) for s in ("done", "skipped", "failed")}
    resumed = sum(r["status"] == "resumed" for r in rows)
    if resumed:
        counts["resumed"] = resumed
    other = len(rows) - sum(counts.values())
    console.print(", ".join(f"{n} {s}" for s, n in counts.items()) + (f", {other} incomplete" if other else ""))


def calibrate(record: RunRecord) -> None:
    result = record.to_json()  # the flat view, as result.json has it
    table = Table(
        title=f"Calibration to {result['target']}: loss {result['start_loss']:.4g} -> {result['loss']:.4g} "
        f"({result['n_evaluations']} evaluations, {result['wall_s']:.0f} s)"
    )
    for col in ("constraint", "target (m/s)", "model (m/s)", "configuration", "error"):
        table.add_column(col)
    for row in result["rows"]:
        table.add_row(
            row["constraint"],
            f"{row['target_velocity_mps']:.4f}",
            f"{row['model_velocity_mps']:.4f}",
            row["model_config"],
            f"{row['rel_error']:+.1%}",
        )
    console.print(table)
    console.print("fitted: " + (" ".join(result["overrides"]) or "(the defaults)"))
    console.print(f"run: {result['run_dir']} (fitted.yaml, residuals.csv, residuals.md, residuals.png)")


def report(result: dict) -> None:
    for ex in result["excluded"]:
        console.print(f"left out {ex.run_dir}: {ex.reason}")
    keys = result["setting_keys"]
    console.print(
        f"{result['runs']} runs, {result['constraints']} constraints"
        + (f", {result['groups']} groups by constraint and {', '.join(keys)}" if keys else "")
    )
    for path in result["written"]:
        console.print(f"wrote {path}")


def runs(rows, keys: list[str], form: str = "table") -> None:
    """``wormopt runs``: ``rows`` (a DataFrame from :func:`listing.list_runs`) as a table for people, or as
    JSON or CSV for scripts."""
    import json
    import sys

    from wormopt.report.listing import COLUMNS

    if form == "json":
        records = [{k: (list(v) if isinstance(v, tuple) else v) for k, v in r.items()} for r in rows.to_dict("records")]
        sys.stdout.write(json.dumps(records, indent=2, default=str) + "\n")
        return
    if form == "csv":
        from wormopt.report.grouping import text

        flat = rows.drop(columns=["directory", "setting"])
        flat["masked"] = [None if m is None else text(tuple(m)) for m in flat["masked"]]  # [6,7], as filtered
        flat["sweep_jobs"] = [" ".join(jobs) for jobs in flat["sweep_jobs"]]
        flat.to_csv(sys.stdout, index=False)
        return
    if rows.empty:
        console.print("no runs")
        return
    # piped or captured: one line per run (no folding at 80 columns), as grep and a reader want
    out = console if console.is_terminal else Console(width=400)
    table = Table(
        title=f"{len(rows)} runs" + (f", differing in {', '.join(keys)}" if keys else ""), title_justify="left"
    )
    for col in COLUMNS:
        table.add_column(col, overflow="fold")
    for _, r in rows.iterrows():
        table.add_row(*("" if r[c] is None else str(r[c]) for c in COLUMNS))
    out.print(table)
    counts = rows["status"].value_counts()
    out.print(", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
