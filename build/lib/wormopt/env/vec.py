"""A stable-baselines3 VecEnv over a batched core: all copies step in one simulator call.

It behaves like ``DummyVecEnv([Monitor(TimeLimit(single_env, limit))] * n)``: on a finished
episode the info has ``terminal_observation``, ``TimeLimit.truncated`` and ``episode`` (r, l, t),
and the copy is reset at once (the tests hold the two to the same transitions).
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from wormopt.env.core import step_info


class BatchedVecEnv(VecEnv):
    """``core`` is a :class:`~wormopt.env.paper.PaperCore` or :class:`~wormopt.env.placement.PlacementCore`."""

    def __init__(self, core: Any, observation_space: gym.Space, action_space: gym.Space, time_limit: int) -> None:
        if time_limit < 1:
            raise ValueError(f"time_limit must be >= 1, got {time_limit}")
        self.render_mode = None  # read by VecEnv.__init__
        super().__init__(core.n, observation_space, action_space)
        self.core, self.time_limit = core, time_limit
        self._actions: np.ndarray | None = None
        self.episode_return = np.zeros(core.n)
        self.episode_length = np.zeros(core.n, dtype=np.int64)
        self.t_start = time.time()

    def reset(self) -> np.ndarray:
        everyone = np.arange(self.num_envs)
        self.core.reset(everyone)
        self.episode_return[:], self.episode_length[:] = 0.0, 0
        self._reset_seeds()
        self._reset_options()
        return self.core.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        result = self.core.step(self._actions)
        self.episode_return += result.reward
        self.episode_length += 1
        truncated = (self.episode_length >= self.time_limit) & ~result.terminated
        done = result.terminated | truncated
        obs = self.core.observe()
        infos = [{**step_info(result, b), "TimeLimit.truncated": bool(truncated[b])} for b in range(self.num_envs)]
        for b in np.flatnonzero(done):
            infos[b]["terminal_observation"] = obs[b]
            infos[b]["episode"] = {
                "r": round(float(self.episode_return[b]), 6),
                "l": int(self.episode_length[b]),
                "t": round(time.time() - self.t_start, 6),
            }
        if done.any():
            finished = np.flatnonzero(done)
            self.core.reset(finished)
            self.episode_return[finished], self.episode_length[finished] = 0.0, 0
            obs = self.core.observe()
        return obs, result.reward.astype(np.float32), done, infos

    def action_masks(self) -> np.ndarray:
        return self.core.action_masks()

    def get_state(self) -> dict[str, Any]:
        """Everything that determines the next transitions (for exact resume)."""
        state = {name: getattr(self.core, name).copy() for name in self.core.STATE}
        rng = getattr(self.core, "rng", None)
        return {
            **state,
            "episode_return": self.episode_return.copy(),
            "episode_length": self.episode_length.copy(),
            "rng": None if rng is None else rng.bit_generator.state,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        for name in self.core.STATE:
            getattr(self.core, name)[...] = state[name]
        self.episode_return[...], self.episode_length[...] = state["episode_return"], state["episode_length"]
        if state.get("rng") is not None:
            self.core.rng.bit_generator.state = state["rng"]

    # -- VecEnv plumbing -------------------------------------------------------------------
    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: VecEnvIndices = None, **kwargs: Any) -> list[Any]:
        idx = self._get_indices(indices)
        if method_name == "action_masks":
            return list(self.action_masks()[list(idx)])
        raise AttributeError(f"BatchedVecEnv copies have no method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(list(self._get_indices(indices)))

    def seed(self, seed: int | None = None) -> Sequence[None]:
        self.action_space.seed(seed)
        if hasattr(self.core, "seed"):  # placement's exploring starts
            self.core.seed(seed)
        return [None] * self.num_envs

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
