"""``wormopt sweep``: many training runs as one Hydra multirun.

``a..b`` is an inclusive integer range; Hydra's own ``range()``, ``choice()`` and comma lists work
too. Every job is composed and validated before anything starts. A job whose configuration already
has a done run is skipped (unless ``--force``); a failing job is recorded and the others go on.
"""

from __future__ import annotations

import functools
import re
import secrets
import threading
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, Sequence

from wormopt.config.compose import compose
from wormopt.errors import ConfigError
from wormopt.runs import index
from wormopt.runs.files import write_json

RANGE = re.compile(r"^([\w./@-]+)=(-?\d+)\.\.(-?\d+)$")
ONE_CORE = ["sim.threads=1", "ppo.torch_threads=1"]  # a job per core; a later override wins
FINAL = ("done", "failed", "skipped", "resumed", "interrupted")


def _user_overrides(job: Sequence[str]) -> list[str]:
    """A job's overrides as the user wrote them: without the per-core threads, Hydra's keys and force."""
    return [o for o in job if o not in ONE_CORE and not o.startswith(("hydra.", "force="))]


def expand_ranges(overrides: Sequence[str]) -> list[str]:
    """``budget=1..3`` -> ``budget=1,2,3``; everything else is passed to Hydra unchanged."""
    out = []
    for item in overrides:
        match = RANGE.match(item)
        if match:
            key, lo, hi = match.group(1), int(match.group(2)), int(match.group(3))
            if lo > hi:
                raise ConfigError(f"{item}: an a..b range needs a <= b")
            item = f"{key}=" + ",".join(str(v) for v in range(lo, hi + 1))
        out.append(item)
    return out


def job_overrides(overrides: Sequence[str]) -> list[list[str]]:
    """The override list of every job Hydra's basic sweeper will launch."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
        batches = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    except HydraException as exc:
        raise ConfigError(str(exc).strip().splitlines()[0]) from None
    return [list(job) for batch in batches for job in batch]


@dataclass(frozen=True)
class Plan:
    overrides: list[str]  # for Hydra, with the sweep directory
    jobs: list[list[str]]
    sweep_dir: Path


def plan(overrides: Sequence[str], force: bool = False) -> Plan:
    """Expand, validate every job, and fix the sweep directory; raises ConfigError (one line)."""
    from wormopt.runs.train_task import check

    args = [*ONE_CORE, *expand_ranges(overrides), *(["force=true"] if force else [])]
    user_dir = next((a.split("=", 1)[1] for a in args if a.startswith("hydra.sweep.dir=")), None)
    # absolute: launcher workers may live on with another working directory
    sweep_dir = (
        Path(user_dir)
        if user_dir
        else Path("runs") / "sweep" / (datetime.now().strftime("%Y%m%d-%H%M%S") + "-" + secrets.token_hex(3))
    ).resolve()
    args = [a for a in args if not a.startswith("hydra.sweep.dir=")] + [f"hydra.sweep.dir={sweep_dir}"]
    jobs = job_overrides(args)
    for job in jobs:
        try:
            check(compose(job))
        except ConfigError as exc:
            raise ConfigError(f"job {' '.join(_user_overrides(job))}: {exc}") from None
    return Plan(args, jobs, sweep_dir)


def job(cfg: Any, run_dir: Path, roots: Sequence[Path] = ()) -> dict:
    """One sweep job (in a launcher's worker): skip what is done, resume what was interrupted, else
    train; a failure is recorded, never raised. ``roots``: where earlier runs are looked for (absolute)."""
    from omegaconf import open_dict

    from wormopt.training.train import train

    key = index.config_key(cfg)
    target = run_dir
    if not cfg.force:
        existing = index.find_run(key, [run_dir, *roots], "done")
        if existing == run_dir:  # this very job ran before (a sweep re-run in the same directory)
            return index.read_result(run_dir)
        if existing is not None:
            return _record(
                run_dir, {"command": "sweep-job", "status": "skipped", "config_key": key, "existing_run": str(existing)}
            )
        interrupted = index.find_run(key, [run_dir, *roots], "interrupted")
        if interrupted is not None and (interrupted / "checkpoint.pt").is_file():
            target = interrupted  # continue it where it stopped, in its own directory
            with open_dict(cfg):
                cfg.resume = str(interrupted)
    try:
        result = train(cfg, target, progress=False)
        if target != run_dir:
            _record(
                run_dir, {"command": "sweep-job", "status": "resumed", "config_key": key, "existing_run": str(target)}
            )
        return result
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - one failing job must not stop the sweep
        return _record(
            run_dir,
            {
                "command": "train",
                "status": "failed",
                "config_key": key,
                "error": f"{type(exc).__name__}: {exc}".splitlines()[0],
            },
        )


def _record(run_dir: Path, result: dict) -> dict:
    write_json(run_dir / "result.json", {**result, "run_dir": str(run_dir)})
    return result


def summary(sweep_dir: Path) -> list[dict]:
    """One row per job directory of the sweep: job number, overrides, status, where the result is."""
    import yaml

    rows = []
    for job_dir in sorted(
        (p for p in Path(sweep_dir).iterdir() if p.is_dir() and p.name.isdigit()), key=lambda p: int(p.name)
    ):
        result = index.read_result(job_dir) or {"status": "incomplete"}
        if result.get("status") in ("skipped", "resumed"):  # show the earlier run's answer
            earlier = index.read_result(Path(result["existing_run"])) or {}
            result = {**earlier, **result}
        saved = job_dir / ".hydra" / "overrides.yaml"
        overrides = yaml.safe_load(saved.read_text()) if saved.is_file() else []
        rows.append(
            {
                "job": int(job_dir.name),
                "overrides": _user_overrides(overrides),
                "status": result.get("status"),
                "run_dir": result.get("existing_run", str(job_dir)),
                "config": result.get("config"),
                "gap": result.get("gap"),
                "reached": result.get("reached_optimum"),
                "error": result.get("error"),
            }
        )
    # show what varies between jobs; what they share is the same for all
    shared = set.intersection(*(set(r["overrides"]) for r in rows)) if len(rows) > 1 else set()
    for r in rows:
        r["overrides"] = " ".join(o for o in r["overrides"] if o not in shared) or "(defaults)"
    return rows


class Watcher(threading.Thread):
    """Counts finished job directories while the sweep runs and shows them as a progress bar."""

    def __init__(self, sweep_dir: Path, total: int) -> None:
        super().__init__(daemon=True)
        self.sweep_dir, self.total = Path(sweep_dir), total
        self.stopped = threading.Event()

    def finished(self) -> int:
        if not self.sweep_dir.is_dir():
            return 0
        return sum((index.read_result(d) or {}).get("status") in FINAL for d in self.sweep_dir.iterdir() if d.is_dir())

    def run(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(
            TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=Console(stderr=True)
        ) as bar:
            task = bar.add_task("jobs", total=self.total)
            while not self.stopped.wait(0.5):
                bar.update(task, completed=self.finished())
            bar.update(task, completed=self.finished())

    def stop(self) -> None:
        self.stopped.set()
        self.join(timeout=5)


def run(overrides: Sequence[str], force: bool = False, progress: bool = True) -> tuple[Plan, list[dict]]:
    """Plan, launch through Hydra (joblib by default), and summarise."""
    from wormopt.runs.launcher import launch

    the_plan = plan(overrides, force)
    watcher = Watcher(the_plan.sweep_dir, len(the_plan.jobs)) if progress else None
    if watcher is not None:
        watcher.start()
    try:
        roots = sorted({the_plan.sweep_dir.parent, (Path.cwd() / "runs").resolve()})
        launch("train", functools.partial(job, roots=roots), the_plan.overrides, multirun=True)
    finally:
        if watcher is not None:
            watcher.stop()
    time.sleep(0)  # let the progress bar's last frame out before the table
    return the_plan, summary(the_plan.sweep_dir)
