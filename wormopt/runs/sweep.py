"""``wormopt sweep``: many training, search or (``--codesign``) co-design runs as one Hydra multirun that survives
preemption.

``a..b`` is an inclusive integer range; Hydra's own ``range()``, ``choice()`` and comma lists work
too. Every job is composed and validated before anything starts. Each job first claims its own
directory (a lock held for its life), so two sweeps on one directory never run a job twice; then:
a done run of its configuration (in its own directory or in the runs index) is reused or skipped
(unless ``--force``); an interrupted or dead run of it (killed, preempted, timed out) is resumed from
its checkpoint; otherwise it trains. A failing job is recorded and the others go on. Earlier runs are
looked for only in the sweep's own job directories and the runs index, never in the folders around.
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
from typing import Any, Sequence, cast

from wormopt import yamlfile
from wormopt.config.compose import compose
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError
from wormopt.record import record as records
from wormopt.record import settings
from wormopt.record.index import RunIndex, find
from wormopt.record.life import RunBusy, claim, is_alive, sigterm_as_interrupt
from wormopt.record.record import Marker, RunRecord, Status, try_read

RANGE = re.compile(r"^([\w./@-]+)=(-?\d+)\.\.(-?\d+)$")
ONE_CORE = ["sim.threads=1", "ppo.torch_threads=1"]  # a job per core; a later override wins
FINAL = ("done", "failed", "skipped", "resumed", "interrupted")  # a job directory that says one of these is over
RESUMED_FROM = "resumed_from_timestep"  # a job's record: the checkpoint's timestep its run continued from


def _user_overrides(job: Sequence[str]) -> list[str]:
    """A job's overrides as the user wrote them: without the per-core threads, Hydra's keys and force."""
    return [o for o in job if o not in ONE_CORE and not o.startswith(("hydra.", "force=", "runs_root="))]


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


def command_of(cfg: WormoptConf, codesign: bool = False) -> str:
    """A job's command: codesign in a ``--codesign`` sweep, else train, search or oracle (by the method)."""
    from wormopt.runs import search_task

    return "codesign" if codesign else search_task.command_of(cfg)


def plan(overrides: Sequence[str], force: bool = False, codesign: bool = False) -> Plan:
    """Expand, validate every job, and fix the sweep directory; raises ConfigError (one line).

    A sweep directory may be used again by the same sweep (to finish or resume it), never by another:
    a job directory whose run has another configuration stops the sweep before anything runs."""
    from wormopt.runs import codesign_task, search_task
    from wormopt.runs.launcher import check_places, make_dir

    check = codesign_task.check if codesign else search_task.check  # the method's checks: training's for ppo

    args = [*ONE_CORE, *expand_ranges(overrides), *(["force=true"] if force else [])]
    user_dir = next((a.split("=", 1)[1] for a in args if a.startswith("hydra.sweep.dir=")), None)
    # absolute: launcher workers may live on with another working directory
    sweep_dir = (
        Path(user_dir)
        if user_dir
        else Path("runs") / "sweep" / (datetime.now().strftime("%Y%m%d-%H%M%S") + "-" + secrets.token_hex(3))
    ).absolute()
    args = [a for a in args if not a.startswith("hydra.sweep.dir=")] + [f"hydra.sweep.dir={sweep_dir}"]
    jobs = job_overrides(args)
    cfgs = []
    for job_args in jobs:
        try:
            cfg = compose(job_args)
            check(cfg)
            check_places(cfg)
        except ConfigError as exc:
            raise ConfigError(f"job {' '.join(_user_overrides(job_args))}: {exc}") from None
        cfgs.append(cfg)
    for number, cfg in enumerate(cfgs):
        earlier = try_read(sweep_dir / str(number))
        command = command_of(cfg, codesign)
        if earlier is not None and not same_configuration(earlier, sweep_dir / str(number), cfg, command):
            raise ConfigError(
                f"hydra.sweep.dir={sweep_dir} holds another sweep (job {number} there has another configuration): "
                "choose a new directory"
            )
    runs_root = Path(str(cfgs[0].runs_root)).absolute()  # one index for the sweep and its workers
    make_dir(sweep_dir, "hydra.sweep.dir")
    return Plan([*args, f"runs_root={runs_root}"], jobs, sweep_dir)


def same_configuration(record: RunRecord, run_dir: Path, cfg: WormoptConf, command: str) -> bool:
    """Whether the run in ``run_dir`` (its ``record``) computes what ``cfg`` does: the same configuration key,
    or a run saved before some keys existed whose saved config differs from ``cfg`` in none but those, left at
    their defaults (an upgraded wormopt continues its sweeps)."""
    if record.config_key in (None, settings.config_key(cfg, command)):
        return True
    saved = run_dir / ".hydra" / "config.yaml"
    if not saved.is_file():
        return False
    from omegaconf import OmegaConf

    then = settings.configuration(OmegaConf.load(saved), command)
    return not settings.changed_keys(then, settings.configuration(cfg, command))


def _resumable(run_dir: Path, cfg: WormoptConf, key: str, index: RunIndex) -> Path | None:
    """A run of configuration ``key`` (``cfg``'s) to continue: interrupted, or running with no live owner
    (killed, preempted, timed out), with a checkpoint. This job's own directory first (its lock is ours; a run
    there from before some keys existed counts, :func:`same_configuration`), then the index's runs of ``key``."""
    from wormopt.training.checkpoint import FILE

    for candidate in [run_dir, *index.run_dirs()]:
        rec = try_read(candidate)
        if rec is None or rec.command != "train":
            continue
        if rec.config_key != key and not (candidate == run_dir and same_configuration(rec, run_dir, cfg, "train")):
            continue
        if rec.status not in (Status.interrupted, Status.running) or not (candidate / FILE).is_file():
            continue
        if candidate == run_dir or not is_alive(candidate):
            return candidate
    return None


def _mark(run_dir: Path, marker: Marker, key: str, existing: Path, **result: Any) -> RunRecord:
    rec = RunRecord(
        command="sweep-job",
        status=marker,
        run_dir=str(run_dir),
        config_key=key,
        existing_run=str(existing),
        result=result,
    )
    records.write(rec)
    return rec


def _note_resume(run_dir: Path, timestep: int) -> RunRecord:
    """Add ``resumed_from_timestep`` to the record a resumed run just wrote in ``run_dir`` (its own job
    directory): the table and the record then tell a resume from a restart."""
    rec = records.read(run_dir)
    assert rec is not None  # train wrote it
    rec.result[RESUMED_FROM] = timestep
    records.write(rec)
    return rec


def job(cfg: WormoptConf, run_dir: Path, index: RunIndex, codesign: bool = False) -> RunRecord:
    """One sweep job (in a launcher's worker); a failure is recorded, never raised.

    ``method=ppo`` trains (resumable); any other method searches in the job directory: a done search of
    the same configuration is skipped like a done training run, an interrupted one starts from zero.
    ``method=exhaustive`` with ``oracle.shards=n`` computes shard ``oracle.shard`` through the oracle's store
    (an oracle run: skipped when done, as a search). ``codesign``: a ``wormopt codesign`` run, skipped when done
    (``codesign.method=grid oracle.shards=n oracle.shard=i``: a shard of the truth grid into the store)."""
    from omegaconf import DictConfig, open_dict

    from wormopt.runs import codesign_task, search_task, train_task

    run_dir = Path(run_dir).absolute()
    command = command_of(cfg, codesign)
    key = settings.config_key(cfg, command)
    busy = RunRecord(command="sweep-job", status=Marker.busy, run_dir=str(run_dir))  # not written: not ours
    with claim(run_dir) as held:
        if not held:  # another sweep runs this very job now: leave its record alone
            return busy
        own = try_read(run_dir)
        if not cfg.force:
            if own is not None and own.command == command and own.status is Status.done:
                return own  # this very job ran before (the same sweep again)
            done = find(index.run_dirs(), key, [Status.done], command=command)
            if done is not None and done.path.absolute() != run_dir:
                return _mark(run_dir, Marker.skipped, key, done.path)
        target = _resumable(run_dir, cfg, key, index) if command == "train" else None
        resumed_from = None
        if target is not None:
            from wormopt.training import checkpoint

            resumed_from = int(checkpoint.load(target)["num_timesteps"])
            with open_dict(cast(DictConfig, cfg)):  # the typed schema has no room for a new value
                cfg.resume = str(target)
        try:
            if command == "train":
                result = train_task.run(cfg, target or run_dir, index, progress=False)
            elif command == "codesign":
                result = codesign_task.run(cfg, run_dir, index)
            else:
                result = search_task.run(cfg, run_dir, index, progress=False)
        except RunBusy:
            return busy
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - one failing job must not stop the sweep
            written = try_read(target or run_dir)
            if written is not None and written.status is Status.failed:
                return written  # the run's life recorded it
            failed = records.for_run(command, cfg, run_dir)
            failed.status, failed.error = Status.failed, f"{type(exc).__name__}: {exc}".splitlines()[0]
            records.write(failed)
            return failed
        if target is not None and target != run_dir:
            _mark(run_dir, Marker.resumed, key, target, **{RESUMED_FROM: resumed_from})
        elif target is not None:
            result = _note_resume(run_dir, cast(int, resumed_from))
        return result


def summary(sweep_dir: Path) -> list[dict]:
    """One row per job directory of the sweep: job number, overrides, status, where the result is, and the
    timestep a resumed job continued from (None for a job that ran from the start)."""
    rows: list[dict[str, Any]] = []
    for job_dir in sorted(
        (p for p in Path(sweep_dir).iterdir() if p.is_dir() and p.name.isdigit()), key=lambda p: int(p.name)
    ):
        rec = try_read(job_dir)
        result = {"status": "incomplete"} if rec is None else rec.to_json()
        if rec is not None and rec.status is Status.running and not is_alive(job_dir):
            result["status"] = "dead"  # killed: the next run of the sweep resumes it
        if rec is not None and rec.existing_run:  # show the earlier run's answer
            earlier = try_read(Path(rec.existing_run))
            result = {**(earlier.to_json() if earlier else {}), **result}
        saved = job_dir / ".hydra" / "overrides.yaml"
        overrides = yamlfile.load(saved.read_text()) if saved.is_file() else []
        rows.append(
            {
                "job": int(job_dir.name),
                "overrides": _user_overrides(overrides),
                "status": result.get("status"),
                "run_dir": result.get("existing_run") or str(job_dir),
                "config": result.get("config"),
                "gap": result.get("gap"),
                "reached": result.get("reached_optimum"),
                "error": result.get("error"),
                # the job's own record only: a skipped job's earlier run may have been resumed in its own sweep
                RESUMED_FROM: None if rec is None else rec.get(RESUMED_FROM),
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
        return sum(
            rec is not None and rec.status.value in FINAL
            for rec in (try_read(d) for d in self.sweep_dir.iterdir() if d.is_dir())
        )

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


def run(
    overrides: Sequence[str], force: bool = False, progress: bool = True, codesign: bool = False
) -> tuple[Plan, list[dict]]:
    """Plan, launch through Hydra (joblib by default), and summarise. SIGTERM stops the sweep like
    Ctrl-C (each job's run is left interrupted and resumable); run the same sweep again to go on."""
    from wormopt.runs.launcher import launch_sweep

    the_plan = plan(overrides, force, codesign)
    watcher = Watcher(the_plan.sweep_dir, len(the_plan.jobs)) if progress else None
    if watcher is not None:
        watcher.start()
    try:
        with sigterm_as_interrupt():
            task = functools.partial(job, codesign=codesign)
            launch_sweep("sweep", task, the_plan.overrides)  # a job log is sweep.log
    finally:
        if watcher is not None:
            watcher.stop()
    time.sleep(0)  # let the progress bar's last frame out before the table
    return the_plan, summary(the_plan.sweep_dir)
