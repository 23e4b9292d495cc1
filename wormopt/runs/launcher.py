"""Run a task under Hydra, so every command gets Hydra's run directories, sweeps and launchers.

A task is ``task(cfg, run_dir) -> dict``. :func:`launch` composes and validates first (bad input
never creates a directory), then hands the overrides to ``hydra.main``. A task that raises a
:class:`WormoptError` has its fresh run directory removed, and the error is re-raised to the CLI.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from wormopt.config.compose import CONF_DIR, PRIMARY, compose, setup
from wormopt.errors import WormoptError
from wormopt.runs.files import start_provenance

Task = Callable[[Any, Path], dict]
Check = Callable[[Any], None]


def _fresh(run_dir: Path) -> bool:
    """Only Hydra's own files are there: the directory was made for this run."""
    return all(p.name == ".hydra" or p.suffix == ".log" for p in run_dir.iterdir())


def launch(
    command: str, task: Task, overrides: Sequence[str], check: Check | None = None, multirun: bool = False
) -> dict:
    """Compose, validate with ``check``, run ``task`` in a new run directory; returns its result
    with ``run_dir`` added. Raises :class:`WormoptError` (one line) for bad input or bad physics.

    ``multirun``: a Hydra sweep through the configured launcher; the caller has validated every job,
    each job writes its own result, and the return value is empty.
    """
    start_provenance()
    if not multirun:
        cfg = compose(overrides, with_hydra=True)
        if check is not None:
            check(cfg)
    import hydra
    from hydra.core.hydra_config import HydraConfig

    outcome: dict[str, Any] = {}

    def job(cfg: Any) -> None:
        run_dir = Path(HydraConfig.get().runtime.output_dir)
        fresh = _fresh(run_dir)
        try:
            outcome["result"] = {**task(cfg, run_dir), "run_dir": str(run_dir)}
        except WormoptError as exc:
            outcome["error"] = exc
            if fresh:
                outcome["remove"] = run_dir

    setup()
    app = hydra.main(config_path=str(CONF_DIR), config_name=PRIMARY, version_base="1.3")(job)
    argv = sys.argv
    sys.argv = [command, *(["--multirun"] if multirun else []), *overrides, f"hydra.job.name={command}"]
    try:
        app()
    finally:
        sys.argv = argv
    if "remove" in outcome:
        shutil.rmtree(outcome["remove"], ignore_errors=True)
    if "error" in outcome:
        raise outcome["error"]
    return outcome.get("result", {})
