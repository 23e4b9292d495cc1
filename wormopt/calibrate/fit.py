"""``calibrate(calibration, run_dir)``: fit model parameters and options to a target's measured velocities."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Any

from wormopt.calibrate import outputs, residuals, search
from wormopt.calibrate.log import LOG_NAME, EvalLog
from wormopt.calibrate.parameters import Space, build_space, model_at, nested, start_point, value_of
from wormopt.calibrate.targets import Target, load_targets
from wormopt.config.calibrate import Calibration
from wormopt.errors import PhysicsError
from wormopt.model.params import WormModel
from wormopt.record.settings import flatten

# loss of a point whose model is not physical or collapses (finite, so every optimiser can compare it)
PENALTY = 1e6


def fingerprint(calibration: Calibration) -> dict[str, Any]:
    """The settings that decide every number of a calibration, flattened under the config's section names (the base
    model's dynamics, gait and sim, the target, the calibrate settings, the seed): the same dict as the logs written
    from the composed config hold, so they resume. Not sim.threads, and not calibrate.max_evals: both optimisers walk
    the same path whatever their limit, so a finished run continues with a larger max_evals to the answer of a run
    started with it."""
    base = calibration.base
    tree: dict[str, Any] = {
        "dynamics": asdict(base.dynamics),
        "gait": asdict(base.gait),
        "sim": asdict(base.sim),
        "target": asdict(calibration.target),
        "calibrate": asdict(calibration.settings),
    }
    tree["sim"].pop("threads")
    tree["calibrate"].pop("max_evals")
    tree["seed"] = calibration.seed
    return flatten(tree)


class _Objective:
    """Loss of a point: from the log if it was evaluated before, else simulated and logged."""

    def __init__(self, base: WormModel, targets: list[Target], log: EvalLog, tick: Callable[[str], None]) -> None:
        self.base, self.targets, self.log, self.tick = base, targets, log, tick
        self.layouts: dict[bool, residuals.Layout] = {}
        self.order: list[dict[str, Any]] = []  # entries in the order the optimiser asked for them
        self.simulated = 0

    def entry(self, point: dict[str, Any]) -> dict[str, Any]:
        point = {k: float(v) if not isinstance(v, str) else v for k, v in point.items()}
        entry = self.log.get(point)
        if entry is None:
            start, n_configs = time.perf_counter(), 0
            try:
                model = model_at(self.base, point)
                matter = residuals.masks_matter(model)
                if matter not in self.layouts:
                    self.layouts[matter] = residuals.make_layout(self.targets, matter)
                layout = self.layouts[matter]
                rows = residuals.evaluate(model, self.targets, layout)
                loss, error, n_configs = residuals.loss(rows), None, layout.n_configs
            except PhysicsError as exc:
                rows, loss, error = None, PENALTY, str(exc)
            entry = {
                "point": point,
                "loss": loss,
                "rows": rows,
                "error": error,
                "n_configs": n_configs,  # configurations simulated for this point
                "eval_s": time.perf_counter() - start,
            }
            self.log.append(entry)
            self.simulated += 1
        self.order.append(entry)
        best = min(e["loss"] for e in self.order)
        self.tick(f"loss {entry['loss']:.4g} best {best:.4g}")
        return entry

    def __call__(self, point: dict[str, Any]) -> float:
        return float(self.entry(point)["loss"])


@contextmanager
def progress_bar(label: str, total: int, enabled: bool) -> Iterator[Callable[[str], None]]:
    """A rich bar of loss evaluations on stderr (rich, as training's and the sweep's bars); ``tick(note)``
    counts one evaluation and shows ``note`` (the loss) beside the bar."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    noted = TextColumn("{task.fields[note]}")
    with Progress(*columns, noted, console=Console(stderr=True), disable=not enabled) as bar:
        task = bar.add_task(label, total=total, note="")
        yield lambda note: bar.update(task, advance=1, note=note)


def _space_and_targets(calibration: Calibration) -> tuple[Space, str, list[Target]]:
    """The search space and the target's name and rows, validated (one line for bad input)."""
    space = build_space(calibration.settings, calibration.base)
    name, targets = load_targets(calibration.target, calibration.base.n)
    return space, name, targets


def check(calibration: Calibration) -> None:
    """Validate a calibration without simulating (for the CLI, before a run directory exists):
    one-line :class:`ConfigError` / :class:`PhysicsError`."""
    _space_and_targets(calibration)


def evaluate_target(calibration: Calibration) -> list[dict]:
    """Residual rows of the base model against the target, no fitting (one loss evaluation):
    the "default model" columns of a report."""
    model = calibration.base
    _, targets = load_targets(calibration.target, model.n)
    return residuals.evaluate(model, targets, residuals.make_layout(targets, residuals.masks_matter(model)))


def calibrate(calibration: Calibration, run_dir: Path, progress: bool = True) -> dict:
    """Fit ``calibrate.params`` and ``calibrate.options`` of the base model to the target; write
    fitted.yaml, residuals.csv, residuals.md and residuals.png into ``run_dir``.

    Resumable: every evaluation is logged in ``run_dir/calibration_log.jsonl`` before it is used; calling
    again on the same ``run_dir`` after an interruption replays the log and gives the same answer as an
    uninterrupted run (also with a larger ``calibrate.max_evals``: the run goes on from where it ended).

    Returns the fitted ``point`` (dotted keys), ``fitted`` (nested), ``overrides``, ``loss``, residual
    ``rows``, ``start_loss``/``start_rows`` (the base model), ``wall_s``, ``n_evaluations`` (loss
    evaluations asked for), ``n_simulated`` (of them simulated in this call), ``configs_per_evaluation``.
    Raises :class:`ConfigError` / :class:`PhysicsError` with one line for bad input.
    """
    wall = time.perf_counter()
    run_dir = Path(run_dir)
    base, settings = calibration.base, calibration.settings
    space, name, targets = _space_and_targets(calibration)
    log = EvalLog(run_dir / LOG_NAME, fingerprint(calibration))
    combos = space.combinations()
    total = 1 + (int(settings.max_evals) * len(combos) if settings.method == "scipy" else int(settings.max_evals))
    with progress_bar(f"calibrate {name}", total, progress) as tick:
        objective = _Objective(base, targets, log, tick)
        x0 = start_point(base, space)
        start = {**dict(zip(space.params, x0)), **{k: str(value_of(base, k)) for k in space.options}}
        start_entry = objective.entry(start)
        if start_entry["rows"] is None:
            raise PhysicsError(f"the starting model is not physical: {start_entry['error']}")
        if settings.method == "scipy":
            search.run_scipy(space, objective, x0, settings)
        else:
            search.run_optuna(space, objective, start, settings, calibration.seed)
    best = min(objective.order, key=lambda e: e["loss"])  # ties: the first asked for
    point = {k: best["point"][k] for k in (*space.params, *space.options)}
    result = {
        "status": "done",
        "command": "calibrate",
        "target": name,
        "method": str(settings.method),
        "point": point,
        "fitted": nested(point),
        "overrides": outputs.overrides(point),
        "loss": float(best["loss"]),
        "rows": best["rows"],
        "start_point": start_entry["point"],
        "start_loss": float(start_entry["loss"]),
        "start_rows": start_entry["rows"],
        "n_evaluations": len(objective.order),
        "n_distinct": len({id(e) for e in objective.order}),
        "n_simulated": objective.simulated,
        "configs_per_evaluation": sorted({e["n_configs"] for e in objective.order if e["rows"] is not None}),
        "simulate_s": float(sum(e["eval_s"] for e in {id(e): e for e in objective.order}.values())),
    }
    outputs.write_all(run_dir, result)
    result["wall_s"] = time.perf_counter() - wall
    return result
