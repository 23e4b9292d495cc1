"""wormopt's sweeper (``hydra/sweeper=planned``): Hydra's basic sweeper without its own check of every job.

Before a sweep starts, ``wormopt sweep`` composes and checks every job (``wormopt.runs.sweep.plan``), and the
launcher composes each again to run it. The basic sweeper's check in between would compose every job a third
time, one after another in the sweep's own process before the first job starts (a quarter of a second each:
over a minute for a sweep of 300 jobs). Here, as a Hydra plugin must be, so that ``wormopt.yaml`` can choose it.
"""

# no `from __future__ import annotations`: Hydra executes plugin modules outside sys.modules, where a dataclass
# cannot resolve string annotations
from collections.abc import Sequence
from dataclasses import dataclass

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf  # hydra-core 1.3 (pinned)
from hydra.core.config_store import ConfigStore


@dataclass
class PlannedSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.wormopt_sweeper.PlannedSweeper"


ConfigStore.instance().store(group="hydra/sweeper", name="planned", node=PlannedSweeperConf, provider="wormopt")


class PlannedSweeper(BasicSweeper):
    """The basic sweeper (the same jobs, numbers and batches) for sweeps whose jobs were composed before."""

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        """Nothing to do: the sweep's plan composed and checked every job before the sweep began."""
