"""The answer key every command compares with: the oracle's table of a constraint, from the disk store when
it holds one, else enumerated (and stored) when the constraint allows at most ``limit`` configurations, else
unknown (None). Training, search, the report and ``wormopt oracle`` all go through :func:`answer_key`, so one
physics is enumerated once per store (docs/model.md §6: the simulator is deterministic, a stored velocity is exact).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from wormopt.config.enumeration import DEFAULT_LIMIT
from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel
from wormopt.simulator import oracle
from wormopt.simulator.oracle import OracleTable
from wormopt.simulator.store import OracleStore

ProgressCallback = Callable[[int, int], None]  # (configurations done, of total), after each chunk


def answer_key(
    model: WormModel,
    constraint: Constraint,
    store: OracleStore | None,
    limit: int = DEFAULT_LIMIT,
    progress: ProgressCallback | None = None,
) -> OracleTable | None:
    """The oracle table of ``constraint`` under ``model``: ``store``'s if it has one (whatever its size: a
    merged sharded enumeration counts), else enumerated, saved in ``store`` and returned when the constraint
    allows at most ``limit`` configurations, else None (the optimum is unknown)."""
    if store is not None:
        stored = store.load(model, constraint)
        if stored is not None:
            return stored
    if constraint.count > limit:
        return None
    return oracle.enumerate_velocities(model, constraint, limit=limit, progress=progress, store=store)


@contextmanager
def progress_bar(label: str, enabled: bool = True) -> Iterator[ProgressCallback | None]:
    """A rich bar on stderr for an enumeration, as a ``progress(done, total)`` callback; None (no bar) when
    ``enabled`` is false or stderr is not a terminal. The bar appears only once a first chunk is done, so an
    enumeration of one chunk shows none."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
    from rich.progress import Progress as Bar

    bar: Bar | None = None

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            if done >= total:  # finished in one chunk: nothing to watch
                return
            columns = (TextColumn(label), BarColumn(), MofNCompleteColumn(), TextColumn("configs"), TimeElapsedColumn())
            bar = Bar(*columns, console=Console(stderr=True))
            bar.start()
            bar.add_task(label, total=total)
        bar.update(bar.task_ids[0], completed=done)

    try:
        yield update
    finally:
        if bar is not None:
            bar.stop()


@dataclass(frozen=True)
class AnswerKeys:
    """Where a run's answer keys come from: ``store``, and the oracle's ``limit`` for enumerating one it lacks."""

    store: OracleStore
    limit: int = DEFAULT_LIMIT

    def of(
        self, model: WormModel, constraint: Constraint, progress: ProgressCallback | None = None
    ) -> OracleTable | None:
        return answer_key(model, constraint, self.store, self.limit, progress)
