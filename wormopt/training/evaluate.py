"""The learned configuration: the deterministic masked policy's choice (MODEL.md 7)."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from wormopt.env.paper import PaperCore
from wormopt.env.placement import PlacementCore
from wormopt.model import configuration


def learned_configuration(model: Any, core: PaperCore | PlacementCore, horizon: int) -> str:
    """Roll the deterministic policy once on a fresh single copy (``core.n == 1``).

    placement: the k segments it picks. paper: the configuration it applies most often over an
    episode of ``horizon`` periods (ties: the later one), which is the one it settles on.
    """
    core.reset(np.array([0]))
    applied: list[str] = []
    for _ in range(horizon):
        action, _ = model.predict(core.observe(), deterministic=True, action_masks=core.action_masks())
        result = core.step(action)
        applied.append(configuration.format(result.active[0]))
        if result.terminated[0]:
            return applied[-1]
    counts = Counter(applied)
    top = max(counts.values())
    return next(c for c in reversed(applied) if counts[c] == top)
