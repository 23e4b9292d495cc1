"""A run's setting: its composed config as dotted keys, without where/how to run, the constraint and the seed.

Two runs of one constraint with the same setting differ only in their seed; the report groups by
constraint and by the setting keys whose values differ between the runs it collected.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any, Iterable, Mapping, Sequence

from wormopt import yamlfile
from wormopt.record import settings as record_settings
from wormopt.record.settings import CONSTRAINT_KEYS, HOW_KEYS, ONLY_FOR

# Where or how to run (the run record's rule, plus torch's threads, which the report does not group by),
# and the constraint and seed, which are columns of their own; ``config`` is what simulate was asked for.
NOT_SETTING = (*HOW_KEYS, *CONSTRAINT_KEYS, "ppo.torch_threads", "config", *ONLY_FOR)
MISSING = "-"  # a key a run's config does not have (an older config)


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"ppo": {"n_steps": 20}}`` -> ``{"ppo.n_steps": 20}`` (the run record's flattening); lists become
    tuples (hashable, for grouping)."""
    flat = record_settings.flatten(dict(tree), prefix)
    return {k: tuple(v) if isinstance(v, list) else v for k, v in flat.items()}


def _kept(key: str) -> bool:
    return not any(key == n or key.startswith(n + ".") for n in NOT_SETTING)


def setting_of(config: Mapping[str, Any]) -> dict[str, Any]:
    """The setting of a run from its composed config (nested mapping, as Hydra saves it): for records written
    before they held their own setting."""
    return {k: v for k, v in flatten(config).items() if _kept(k)}


def from_record(setting: Mapping[str, Any]) -> dict[str, Any]:
    """The setting a run's record holds (dotted keys, what its command reads) as the report groups it: lists as
    tuples, without the keys the report never groups by."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in setting.items() if _kept(k)}


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _same(a: Any, b: Any) -> bool:
    """Equal values: numbers by value (30000 == 30000.0), anything else also by type (1 != True)."""
    if _number(a) and _number(b):
        return a == b or (math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


@cache
def defaults() -> dict[str, Any]:
    """The schema's setting, as :func:`flatten` gives settings (lists as tuples): what a key an older run's
    config lacks has always meant."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in record_settings.defaults().items()}


def differing_keys(settings: Iterable[Mapping[str, Any]]) -> list[str]:
    """Dotted keys whose value is not the same in every setting, sorted. A key some lack counts, unless the others
    all hold the schema's default for it (the key is newer than those runs: they ran with that default)."""
    settings = list(settings)
    keys = sorted(set().union(*settings)) if settings else []
    out = []
    for key in keys:
        values = [s.get(key, defaults().get(key, MISSING)) for s in settings]
        if any(not _same(values[0], v) for v in values[1:]):
            out.append(key)
    return out


def text(value: Any) -> str:
    """A setting value as a user would write it in an override: ``30000``, ``0.5``, ``[64,64]``, ``null``."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "[" + ",".join(text(v) for v in value) + "]"
    return str(value)


def label(setting: Mapping[str, Any], keys: Sequence[str]) -> str:
    """Compact name of a setting over ``keys``: ``ppo.total_timesteps=30000 env.exploring_starts=0.5``."""
    return " ".join(f"{k}={text(setting.get(k, MISSING))}" for k in keys)


def sort_key(setting: Mapping[str, Any], keys: Sequence[str]) -> tuple:
    """Numbers in numeric order, then other values by their text, missing keys last."""
    out = []
    for k in keys:
        v = setting.get(k, MISSING)
        out.append((0, float(v), "") if _number(v) else (2, 0.0, "") if v is MISSING else (1, 0.0, text(v)))
    return tuple(out)


def matches(value: Any, wanted: str) -> bool:
    """Does a field or setting value equal a filter value as typed (``30000``, ``done``, ``[6,7]``)?
    The text is read as YAML, as Hydra reads an override; ``text(value)`` matching also counts."""
    import yaml

    if isinstance(value, list):
        value = tuple(value)
    if text(value) == wanted:
        return True
    try:
        parsed = yamlfile.load(wanted)
    except yaml.YAMLError:
        return False
    return _same(value, tuple(parsed) if isinstance(parsed, list) else parsed)
