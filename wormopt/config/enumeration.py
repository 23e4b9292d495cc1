"""Typed settings of the ``oracle`` section: how many configurations the exhaustive oracle may enumerate,
where its answer keys are stored on disk, and which shard of an enumeration a job computes.

They live in config (not in wormopt.simulator) so the schema can hold them without importing the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from wormopt.config.compose import typed
from wormopt.errors import ConfigError

DEFAULT_LIMIT = 2**21  # configurations the oracle enumerates (per shard) before it refuses; the simulator's too
STORE_DIR = "oracle-store"  # beside runs_root/oracle/, where the oracle command's run directories go


@dataclass
class OracleConf:
    """``limit``: configurations the oracle enumerates (per shard) before it refuses; ``store``: the directory
    of stored answer keys (null = ``<runs_root>/oracle-store``); ``shards``: how many disjoint slices an
    enumeration is split into; ``shard``: the one a job computes (null = all of them: ``wormopt oracle``
    merges the stored shards)."""

    limit: int = DEFAULT_LIMIT
    store: Optional[str] = None
    shard: Optional[int] = None
    shards: int = 1


def check(conf: OracleConf) -> None:
    """Raise :class:`ConfigError` (one line, key, value and what is allowed) for a setting out of range."""
    if not isinstance(conf.limit, int) or conf.limit < 1:
        raise ConfigError(f"oracle.limit={conf.limit} is invalid: allowed an integer >= 1")
    if not isinstance(conf.shards, int) or conf.shards < 1:
        raise ConfigError(f"oracle.shards={conf.shards} is invalid: allowed an integer >= 1")
    if conf.store is not None and not str(conf.store).strip():
        raise ConfigError("oracle.store is empty: allowed null (<runs_root>/oracle-store) or a directory")
    if conf.shard is not None and not (isinstance(conf.shard, int) and 0 <= conf.shard < conf.shards):
        raise ConfigError(
            f"oracle.shard={conf.shard} is invalid: allowed null (all shards) or 0..{conf.shards - 1} "
            f"(oracle.shards={conf.shards})"
        )


def from_cfg(cfg: Any) -> OracleConf:
    """The validated ``oracle`` section of a composed config (a DictConfig, a dict or an OracleConf); a config
    without one gets the defaults."""
    conf = typed(cfg if isinstance(cfg, OracleConf) else _get(cfg, "oracle", None), OracleConf, "oracle")
    check(conf)
    return conf


def _get(cfg: Any, key: str, default: Any) -> Any:
    return cfg.get(key, default) if hasattr(cfg, "get") else getattr(cfg, key, default)


def store_root(cfg: Any) -> Path:
    """The store's directory: ``oracle.store``, else ``<runs_root>/oracle-store``."""
    conf = from_cfg(cfg)
    if conf.store is not None:
        return Path(conf.store)
    return Path(str(_get(cfg, "runs_root", "runs"))) / STORE_DIR


def is_sharded(conf: OracleConf) -> bool:
    """One shard of a split enumeration (a sweep job), not the whole table."""
    return conf.shards > 1 and conf.shard is not None
