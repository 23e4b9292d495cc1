"""Run a task under Hydra, so every command gets Hydra's run directories, sweeps and launchers.

A task is ``task(cfg, run_dir, index) -> RunRecord``, the record it wrote. :func:`launch` composes and
validates first, then makes the run directory (bad input, including a directory that cannot be made, never
leaves one behind), then runs the task through Hydra's ``run_job`` (a single run: ``.hydra/``, the job log);
:func:`launch_sweep` runs it through ``hydra.main`` (Hydra's sweeper and launchers). A task that raises a
:class:`WormoptError` has its fresh run directory removed, with the directories and the runs index the run made
around it, and the error is re-raised to the CLI.
"""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from wormopt.config.compose import CONF_DIR, PRIMARY, compose, session, setup
from wormopt.config.schema import WormoptConf
from wormopt.errors import ConfigError, WormoptError
from wormopt.record.files import start_provenance
from wormopt.record.index import RunIndex
from wormopt.record.record import RunRecord

Task = Callable[[Any, Path, RunIndex], RunRecord]
Check = Callable[[WormoptConf], None]


def _fresh(run_dir: Path) -> bool:
    """Only Hydra's own files are there: the directory was made for this run."""
    return all(p.name == ".hydra" or p.suffix == ".log" for p in run_dir.iterdir())


def check_dir(path: Path, key: str) -> Path:
    """Raise one line naming ``key`` if ``path`` cannot be a directory of this run: it is a file, or it would
    be made under one, or where it would be made is not writable. Makes nothing, so a command refused
    afterwards leaves no directory behind; returns ``path`` made absolute."""
    path = Path(path).absolute()
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{key}={path} is a file, not a directory")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{key}={path} cannot be made: Not a directory ({existing} is a file)")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "is not writable" if existing == path else f"cannot be made: {existing} is not writable"
        raise ConfigError(f"{key}={path} {where}")
    return path


def check_places(cfg: WormoptConf) -> None:
    """Every directory a run writes beside its own (``runs_root``'s index, the oracle's store) is named and
    can be made: checked before the run directory exists. An empty name would be the working directory."""
    from wormopt.config import enumeration

    check_dir(_named(cfg.runs_root, "runs_root"), "runs_root")
    if enumeration.from_cfg(cfg).store is not None:  # else it is under runs_root
        check_dir(enumeration.store_root(cfg), "oracle.store")


def _named(value: Any, key: str) -> Path:
    if not str(value).strip():
        raise ConfigError(f"{key} is empty: name a directory")
    return Path(str(value))


def make_dir(path: Path, key: str) -> Path:
    """Create ``path`` (and its parents) or raise one line naming ``key``: a file in the way, no permission."""
    path = check_dir(path, key)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{key}={path} cannot be made: {exc.strerror or exc}") from None
    probe = path / ".wormopt-write-test"
    try:
        probe.touch()
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"{key}={path} is not writable: {exc.strerror or exc}") from None
    return path


def run_dir_of(cfg: DictConfig) -> Path:
    """The run directory the composed config names, resolved once (Hydra's own resolution would draw a
    new random suffix)."""
    return _named(cfg.hydra.run.dir, "hydra.run.dir")


def _hydra_job(task: Task, outcome: dict[str, Any]) -> Callable[[WormoptConf], None]:
    """The function Hydra runs for a job: ``task`` in Hydra's output directory; its record, or the
    :class:`WormoptError` it raised (with the directory to remove if the job made it), goes into ``outcome``."""

    def job(cfg: WormoptConf) -> None:
        from hydra.core.hydra_config import HydraConfig

        job_dir = Path(HydraConfig.get().runtime.output_dir)
        fresh = _fresh(job_dir)
        index = RunIndex(Path(cfg.runs_root))
        try:
            outcome["record"] = task(cfg, job_dir, index)
        except WormoptError as exc:
            outcome["error"] = exc
            if fresh:
                outcome["remove"] = job_dir

    return job


def launch(command: str, task: Task, overrides: Sequence[str], check: Check | None = None) -> RunRecord:
    """Compose, validate with ``check``, run ``task`` in a new run directory; returns the task's record.
    Raises :class:`WormoptError` (one line) for bad input or bad physics.

    The run is composed once and handed to Hydra's ``run_job`` (what ``hydra.main`` does after composing
    twice more: once for the mode, once for the run), which writes ``.hydra/`` and the job log and calls the
    task.
    """
    start_provenance()
    outcome: dict[str, Any] = {}
    job = _hydra_job(task, outcome)
    with session():
        cfg = compose([*overrides, f"hydra.job.name={command}"], with_hydra=True)
        if check is not None:
            check(cfg)
        check_places(cfg)
        index = RunIndex(Path(str(cfg.runs_root))).path
        # what this run makes around its directory, so a refused run takes it away again
        made = _missing(run_dir_of(cfg)) + _missing(index.parent)
        fresh_index = not index.exists()
        run_dir = make_dir(run_dir_of(cfg), "hydra.run.dir")
        try:
            _run_once(cfg, run_dir, job)
        finally:
            if run_dir in made and not any(run_dir.iterdir()):
                outcome["remove"] = run_dir  # Hydra failed before writing anything
            if "remove" in outcome:
                shutil.rmtree(outcome["remove"], ignore_errors=True)
                _tidy(made, index if fresh_index else None, run_dir)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["record"]


def launch_sweep(command: str, task: Task, overrides: Sequence[str]) -> None:
    """A Hydra sweep of ``task`` through ``hydra.main`` and the configured launcher. The caller has validated
    every job and made the sweep directory; each job writes its own record."""
    start_provenance()
    outcome: dict[str, Any] = {}
    _multirun(command, _hydra_job(task, outcome), [*overrides, f"hydra.job.name={command}"])
    if "remove" in outcome:  # a job in this process (the basic launcher) refused in a directory it made
        shutil.rmtree(outcome["remove"], ignore_errors=True)
    if "error" in outcome:
        raise outcome["error"]


def _missing(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet, deepest first."""
    out, path = [], Path(path).absolute()
    while not path.exists():
        out.append(path)
        path = path.parent
    return out


def _tidy(made: list[Path], index: Path | None, run_dir: Path) -> None:
    """After a refused run's directory is removed: the index it started (if it lists only that run) and the
    directories it made around it that are empty again (``runs/``, ``runs/COMMAND/``)."""
    if index is not None and index.is_file():
        import json

        lines = [json.loads(line).get("run_dir") for line in index.read_text().splitlines() if line.strip()]
        if all(Path(d) == run_dir.resolve() for d in lines):
            index.unlink()
    for path in sorted(set(made), key=lambda p: len(p.parts), reverse=True):
        try:
            path.rmdir()
        except OSError:
            pass  # not empty (another run's files) or already gone


def _run_once(cfg: DictConfig, run_dir: Path, job: Callable[[Any], None]) -> None:
    """``Hydra.run`` without its compositions: the run directory fixed, Hydra's callbacks, ``run_job``."""
    from hydra._internal.callbacks import Callbacks  # hydra-core 1.3 (pinned): what Hydra.run builds
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.utils import run_job
    from hydra.types import HydraContext, RunMode
    from omegaconf import open_dict

    with open_dict(cfg):
        cfg.hydra.run.dir = str(run_dir)
        cfg.hydra.mode = RunMode.RUN
    callbacks = Callbacks(cfg)
    context = HydraContext(config_loader=GlobalHydra.instance().config_loader(), callbacks=callbacks)
    callbacks.on_run_start(config=cfg, config_name=PRIMARY)
    ret = run_job(job, cfg, "hydra.run.dir", None, hydra_context=context)
    callbacks.on_run_end(config=cfg, config_name=PRIMARY, job_return=ret)
    _ = ret.return_value  # re-raises what the task raised beyond a WormoptError


def _multirun(command: str, job: Callable[[Any], None], overrides: list[str]) -> None:
    import hydra

    setup()
    app = hydra.main(config_path=str(CONF_DIR), config_name=PRIMARY, version_base="1.3")(job)
    argv = sys.argv
    sys.argv = [command, "--multirun", *overrides]  # hydra.main reads its overrides from the command line
    try:
        app()
    finally:
        sys.argv = argv
