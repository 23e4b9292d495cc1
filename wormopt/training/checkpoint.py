"""Resume points: everything that fixes the rest of a training run, saved at a rollout boundary.

Restoring one and calling ``learn(remaining, reset_num_timesteps=False)`` continues exactly as if
the run had never stopped: same timestep count, same schedules, same random streams.
"""

from __future__ import annotations

import io
import random
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from wormopt.errors import ConfigError
from wormopt.record.files import write_atomic

FILE = "checkpoint.pt"


def capture(model: Any) -> dict[str, Any]:
    """The state of ``model`` (a TwoRateMaskablePPO on a BatchedVecEnv) just before a rollout."""
    return {
        "policy": model.policy.state_dict(),
        "optimizer": model.policy.optimizer.state_dict(),
        "num_timesteps": model.num_timesteps,
        "n_updates": model._n_updates,
        "episode_num": model._episode_num,
        "last_obs": np.copy(model._last_obs),
        "last_episode_starts": np.copy(model._last_episode_starts),
        "ep_info_buffer": list(model.ep_info_buffer or []),
        "env": model.get_env().get_state(),
        "rng": {"torch": th.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
    }


def restore(model: Any, state: dict[str, Any]) -> None:
    model.policy.load_state_dict(state["policy"])
    model.policy.optimizer.load_state_dict(state["optimizer"])
    model.num_timesteps = state["num_timesteps"]
    model._n_updates = state["n_updates"]
    model._episode_num = state["episode_num"]
    model._last_obs = state["last_obs"]
    model._last_episode_starts = state["last_episode_starts"]
    model.ep_info_buffer = deque(state["ep_info_buffer"], maxlen=model._stats_window_size)
    model.ep_success_buffer = deque(maxlen=model._stats_window_size)
    model.get_env().set_state(state["env"])
    th.set_rng_state(state["rng"]["torch"])
    np.random.set_state(state["rng"]["numpy"])
    random.setstate(state["rng"]["python"])


def save(run_dir: Path, state: dict[str, Any]) -> Path:
    buffer = io.BytesIO()
    th.save(state, buffer)
    return write_atomic(Path(run_dir) / FILE, buffer.getvalue())


def load(run_dir: Path) -> dict[str, Any]:
    return th.load(Path(run_dir) / FILE, weights_only=False)


def policy_file(source: Path) -> Path:
    """The ``model.zip`` that ``ppo.init_from=source`` names (a run directory or the file itself); one line
    (ConfigError) if there is none."""
    path = source / "model.zip" if source.is_dir() else source
    if not (path.is_file() and path.suffix == ".zip"):
        raise ConfigError(f"ppo.init_from={source}: no model.zip there (a finished training run directory)")
    return path


def warm_start(model: Any, source: Path) -> None:
    """Start ``model``'s policy from the weights in ``source`` (a run directory or its ``model.zip``); the
    optimizer, counters and random streams stay fresh. One line (ConfigError) if there are none or they do
    not fit: the segments policy fits any N, the mlp policy only its own."""
    from stable_baselines3.common.save_util import load_from_zip_file

    _, params, _ = load_from_zip_file(policy_file(source), device="cpu", load_data=False)
    try:
        model.policy.load_state_dict(params["policy"])
    except (KeyError, RuntimeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"ppo.init_from={source}: its policy does not fit this run's ({first})") from None
