"""What a run computes, as keys: the configuration key, the setting and its key.

A run's *configuration* is its composed config without what only says where or how to run it
(:data:`HOW_KEYS`). Its *setting* is the configuration without the constraint and the seed: runs of
one study share a setting and differ in constraint and seed, and the report groups by setting keys.
"""

from __future__ import annotations

import hashlib
import json
from functools import cache
from typing import Any

from omegaconf import DictConfig, OmegaConf

from wormopt.config.method import unread_sections

# where or how a run runs, not what it computes (threads do not change a number: tests hold it)
Config = Any  # a composed config (a DictConfig typed by WormoptConf) or the same as plain nested dicts

# oracle.limit only decides whether an answer key is enumerated or left unknown, never its numbers, and
# oracle.store only where it is kept (every key of the physics is in its file name)
HOW_KEYS = (
    "hydra",
    "force",
    "resume",
    "runs_root",
    "animation",
    "sim.threads",
    "sim.trajectory_hz",
    "oracle.limit",
    "oracle.store",
)
CONSTRAINT_KEYS = ("budget", "mask.segments", "seed")
# keys only some commands read: they are no part of what any other command computes. The shard is what an
# oracle run or a grid co-design (a sweep's shard job included) computes: shard i of n is another table, or other
# cells, than the whole
ONLY_FOR = {
    "target": ("calibrate",),
    "calibrate": ("calibrate",),
    "oracle.shard": ("oracle", "codesign"),
    "oracle.shards": ("oracle", "codesign"),
    "problems": ("pretrain",),
    "pretrain": ("pretrain",),
    "codesign": ("codesign",),
}
# the sections a command reads, where that is fewer than every section: an oracle run's setting holds no PPO or
# search key (the oracle is deterministic: no seed either), a simulation's holds the one configuration it runs
READS = {
    "oracle": ("dynamics", "gait", "sim", "mask", "budget", "reward", "oracle"),
    "simulate": ("dynamics", "gait", "sim", "mask", "budget", "config"),
    "search": ("dynamics", "gait", "sim", "mask", "budget", "seed", "reward", "method", "oracle"),
    "codesign": ("dynamics", "gait", "sim", "mask", "budget", "seed", "reward", "oracle", "codesign"),
}


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; lists stay values."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True, enum_to_str=True) if OmegaConf.is_config(node) else node


def _dropped(key: str, names: tuple[str, ...]) -> bool:
    return any(key == name or key.startswith(name + ".") for name in names)


def _tree(cfg: Config) -> dict[str, Any]:
    if isinstance(cfg, DictConfig):  # Hydra's node is left unresolved: outside a job it cannot be
        return {str(k): _plain(cfg[k]) for k in cfg if k != "hydra"}
    return dict(cfg)


def configuration(cfg: Config, command: str = "train") -> dict[str, Any]:
    """The dotted keys and values that fix what a ``command`` run computes (enums as their values)."""
    tree = _tree(cfg)
    other = tuple(section for section, only in ONLY_FOR.items() if command not in only)
    # of the methods' sections, the chosen method's only (a training run reads none)
    other += tuple(f"method.{s}" for s in unread_sections(str(tree.get("method", {}).get("name"))))
    reads = READS.get(command)
    return {
        k: v
        for k, v in sorted(flatten(tree).items())
        if not _dropped(k, (*HOW_KEYS, *other)) and (reads is None or _dropped(k, reads))
    }


@cache
def defaults() -> dict[str, Any]:
    """The schema's every key and value (but the how-keys), whichever command reads it: what a key one run's
    setting lacks and another's holds has always meant (a newer key, or a section a newer run leaves out).
    Shared and cached: do not modify it."""
    from wormopt.config.schema import WormoptConf

    tree = flatten(_tree(OmegaConf.structured(WormoptConf)))
    return {k: v for k, v in sorted(tree.items()) if not _dropped(k, HOW_KEYS)}


def changed_keys(saved: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """The keys whose value in ``now`` differs from ``saved`` (two :func:`configuration` dicts), sorted. A key
    one side lacks (newer than a run, or gone) counts as the schema's default, so a run saved before a key
    existed is the same configuration as a new one that leaves the key at its default."""
    base = defaults()
    return [k for k in sorted(set(saved) | set(now)) if saved.get(k, base.get(k)) != now.get(k, base.get(k))]


def setting(cfg: Config, command: str = "train") -> dict[str, Any]:
    """The configuration without budget, mask and seed: what a study's runs share."""
    return {k: v for k, v in configuration(cfg, command).items() if not _dropped(k, CONSTRAINT_KEYS)}


def digest(values: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()[:16]


def config_key(cfg: Config, command: str = "train") -> str:
    """Hash of :func:`configuration`: two runs with one key compute the same numbers."""
    return digest(configuration(cfg, command))


def setting_key(cfg: Config, command: str = "train") -> str:
    return digest(setting(cfg, command))
