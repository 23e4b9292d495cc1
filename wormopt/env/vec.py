"""A stable-baselines3 VecEnv over a batched core (all copies step in one simulator call), and the
VecMonitor that keeps its episode statistics.

``EpisodeMonitor(BatchedVecEnv(core))`` behaves like ``DummyVecEnv([Monitor(single_env)] * n)``: on a
finished episode the info has ``terminal_observation``, ``TimeLimit.truncated`` and ``episode`` (r, l, t),
and the copy is reset at once (the tests hold the two to the same transitions and infos).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from wormopt.env.core import BatchedCore, step_info


class BatchedVecEnv(VecEnv):
    """The copies of ``core``; its spaces are the core's (one copy's), its time limit the core's."""

    def __init__(self, core: BatchedCore) -> None:
        self.render_mode = None  # read by VecEnv.__init__
        super().__init__(core.n, core.observation_space, core.action_space)
        self.core = core
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        self.core.reset(np.arange(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        return self.core.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        assert self._actions is not None, "step_async first"
        result = self.core.step(self._actions)
        done = result.terminated | result.truncated
        obs = self.core.observe()
        infos = [
            {**step_info(result, b), "TimeLimit.truncated": bool(result.truncated[b])} for b in range(self.num_envs)
        ]
        finished = np.flatnonzero(done)
        for b in finished:
            infos[b]["terminal_observation"] = obs[b]
        if len(finished):
            self.core.reset(finished)
            obs = self.core.observe()
        return obs, result.reward, done, infos

    def action_masks(self) -> np.ndarray:
        return self.core.action_masks()

    def get_state(self) -> dict[str, Any]:
        """Everything of the core that determines the next transitions (for exact resume)."""
        rng = self.core.rng
        state = {
            **{name: getattr(self.core, name).copy() for name in self.core.STATE},
            "rng": None if rng is None else rng.bit_generator.state,
        }
        extra = getattr(self.core, "extra_state", None)  # a core with more than arrays (the family env's caches)
        return state if extra is None else {**state, "extra": extra()}

    def set_state(self, state: dict[str, Any]) -> None:
        for name in self.core.STATE:
            getattr(self.core, name)[...] = state[name]
        if self.core.rng is not None and state.get("rng") is not None:
            self.core.rng.bit_generator.state = state["rng"]
        if "extra" in state:
            core: Any = self.core  # the cores that have extra state define set_extra_state beside it
            core.set_extra_state(state["extra"])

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
        self.core.seed(seed)
        return [None] * self.num_envs

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


class EpisodeMonitor(VecMonitor):
    """SB3's VecMonitor, writing ``episode`` as SB3's Monitor does (``r`` the float64 sum of the
    rewards rounded to 6 digits, ``l`` an int), and saving its running returns and lengths with the
    wrapped env's state, so a resumed run continues every unfinished episode exactly."""

    venv: BatchedVecEnv
    episode_returns: np.ndarray  # (B,) float64, the precision Monitor sums in

    def __init__(self, venv: BatchedVecEnv) -> None:
        super().__init__(venv)
        self.episode_returns = np.zeros(self.num_envs)

    def reset(self) -> VecEnvObs:
        obs = super().reset()
        self.episode_returns = np.zeros(self.num_envs)
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = super().step_wait()
        for b in np.flatnonzero(dones):
            episode = infos[b]["episode"]
            episode["r"] = round(float(episode["r"]), 6)
            episode["l"] = int(episode["l"])
        return obs, rewards, dones, infos

    def get_state(self) -> dict[str, Any]:
        """The wrapped env's state (:meth:`BatchedVecEnv.get_state`) and the running episode statistics."""
        return {
            **self.venv.get_state(),
            "episode_returns": self.episode_returns.copy(),
            "episode_lengths": self.episode_lengths.copy(),
            "episode_count": self.episode_count,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        self.venv.set_state(state)
        self.episode_returns = np.array(state["episode_returns"], dtype=np.float64)
        self.episode_lengths = np.array(state["episode_lengths"], dtype=np.int32)
        self.episode_count = int(state["episode_count"])
