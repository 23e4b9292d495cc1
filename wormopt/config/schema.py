"""Typed schema behind ``conf/``: a wrong type or an unknown key fails at composition, before any work.

The physical sections reuse the model's own dataclasses, so MODEL.md's defaults live in one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

from wormopt.model.params import Dynamics, Gait, SimSettings


@dataclass
class MaskConf:
    """Unavailable segments, 1-based (``mask=center2`` is ``[6, 7]``)."""

    segments: List[int] = field(default_factory=list)


@dataclass
class WormoptConf:
    dynamics: Dynamics = field(default_factory=Dynamics)
    gait: Gait = field(default_factory=Gait)
    sim: SimSettings = field(default_factory=SimSettings)
    mask: MaskConf = field(default_factory=MaskConf)
    budget: Optional[int] = None  # exactly this many active actuators; null = any number
    seed: int = 0
    config: Optional[str] = None  # one configuration, head first, e.g. ....XXXXX.. (simulate)


def register() -> None:
    """Put the schema in Hydra's ConfigStore as ``wormopt_schema`` (conf/wormopt.yaml extends it)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="wormopt_schema", node=WormoptConf)
