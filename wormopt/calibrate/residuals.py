"""One loss evaluation: simulate each configuration the targets need once, then take each row's optimum.

Every study constraint is a subset of the 2^N configurations. With ``dynamics.masked_as=inactive`` a
masked segment behaves exactly like an unchosen one, so a configuration's velocity under a mask equals
its unmasked velocity: all rows then share one batch, the union of their configurations (2048 for the
study, whose ``mask=none`` row needs them all). With ``masked_as=passive`` a masked segment loses its
actuator force, so rows are batched per mask and nothing is shared between different masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wormopt.calibrate.targets import Target, pattern_match
from wormopt.model import configuration
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator


@dataclass(frozen=True)
class Layout:
    """Batches to simulate and where each row's configurations sit in them.

    ``batches``: (simulator mask (N,), configurations (U, N)); ``rows``: (batch number, indices (R,))."""

    batches: list[tuple[np.ndarray, np.ndarray]]
    rows: list[tuple[int, np.ndarray]]

    @property
    def n_configs(self) -> int:
        """Configurations simulated per loss evaluation."""
        return sum(len(c) for _, c in self.batches)


def _codes(configs: np.ndarray) -> np.ndarray:
    return (configs.astype(np.int64) << np.arange(configs.shape[1], dtype=np.int64)).sum(axis=1)


def make_layout(targets: list[Target], masks_matter: bool) -> Layout:
    """Group the rows into batches: one for all rows, or one per distinct mask when ``masks_matter``."""
    keys = [tuple(sorted(t.constraint.masked)) if masks_matter else () for t in targets]
    order = list(dict.fromkeys(keys))
    batches, rows = [], []
    for key in order:
        members = [t for t, k in zip(targets, keys) if k == key]
        codes = np.unique(np.concatenate([_codes(t.configs) for t in members]))
        n = members[0].configs.shape[1]
        configs = ((codes[:, None] >> np.arange(n)) & 1).astype(bool)
        batches.append((members[0].constraint.mask_vector() if masks_matter else np.zeros(n, dtype=bool), configs))
    for t, key in zip(targets, keys):
        b = order.index(key)
        rows.append((b, np.searchsorted(_codes(batches[b][1]), _codes(t.configs))))
    return Layout(batches, rows)


def masks_matter(model: WormModel) -> bool:
    """Whether a masked segment differs from an unchosen one (then masked rows are simulated apart)."""
    return model.dynamics.masked_as != "inactive"


def evaluate(model: WormModel, targets: list[Target], layout: Layout) -> list[dict]:
    """Residual rows, one per target: the model's best configuration and velocity [m/s] under the
    row's constraint (ties: first in enumeration order, as the oracle), the relative error and the pattern."""
    velocities = [Simulator(model, mask).steady_state(configs).velocity for mask, configs in layout.batches]
    out = []
    for t, (b, idx) in zip(targets, layout.rows):
        v = velocities[b][idx]
        i = int(np.argmax(v))
        active = t.configs[i]
        out.append(
            {
                "constraint": t.label,
                "target_velocity_mps": t.velocity_mps,
                "model_velocity_mps": float(v[i]),
                "model_config": configuration.format(active),
                "rel_error": (float(v[i]) - t.velocity_mps) / abs(t.velocity_mps),
                "weight": t.weight,
                "target_pattern": t.pattern,
                "target_side": t.side,
                "model_pattern": configuration.pattern(active).words(),
                "pattern_match": pattern_match(t, active),
            }
        )
    return out


def loss(rows: list[dict]) -> float:
    """Weighted sum of squared relative errors [-]."""
    return float(sum(r["weight"] * r["rel_error"] ** 2 for r in rows))
