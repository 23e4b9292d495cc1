"""The environments: API checks, masks honoured, batched VecEnv equal to DummyVecEnv of single envs."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import wormopt.env  # noqa: F401 - registers the envs
from wormopt.config.compose import compose
from wormopt.config.problem import Problem
from wormopt.env.factory import make_vec_env
from wormopt.env.paper import EarthwormEnv
from wormopt.env.placement import PlacementEnv
from wormopt.env.reward import Reward
from wormopt.model.constraint import Constraint

SHORT = ["sim.warmup_cycles=1", "sim.measure_cycles=1"]


@pytest.mark.parametrize(
    "env_id, kwargs", [("wormopt/Earthworm-v0", {}), ("wormopt/EarthwormPlacement-v0", {"budget": 5})]
)
def test_registered_envs_pass_gymnasium_and_sb3_checks(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    assert env.unwrapped.time_limit == (20 if "Placement" not in env_id else 11)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unbounded Box warnings: positions and velocities are unbounded
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped)


def test_paper_env_observation_and_reward_follow_model_md(short_model):
    env = EarthwormEnv(short_model, Constraint(11), Reward(10.0, 0.33))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (25,) and np.all(obs == 0)  # at rest, no displacement from the initial offsets
    obs, reward, terminated, truncated, info = env.step(np.ones(11, int))
    assert reward == pytest.approx(10.0 * info["velocity"] + 0.33 * 11, rel=1e-6)
    assert obs[24] == pytest.approx(obs[12:24].mean(), rel=1e-5)  # centroid velocity = mean velocity
    assert abs(obs[:12].sum()) < 1e-7  # float32 displacements relative to the centroid sum to zero
    assert not terminated and not truncated


def test_paper_env_masked_segment_stays_off(short_model):
    env = EarthwormEnv(short_model, Constraint(11, masked=frozenset({6, 7})))
    env.reset()
    mask = env.action_masks().reshape(11, 2)
    assert mask[5].tolist() == [True, False] and mask[0].tolist() == [True, True]
    _, _, _, _, info = env.step(np.ones(11, int))
    assert info["invalid_action"] and info["configuration"] == "XXXXX..XXXX"


def test_placement_env_masks_and_terminal_reward(short_model):
    env = PlacementEnv(short_model, Constraint(11, budget=3, masked=frozenset({10, 11})))
    env.reset()
    allowed = np.flatnonzero(env.action_masks()) + 1
    assert allowed.tolist() == [1, 2, 3, 4, 5, 6, 7]  # 8 would leave 9 only, too few for two more picks
    for pick, last in ((2, False), (5, False), (9, True)):
        obs, reward, terminated, _, info = env.step(pick - 1)
        assert terminated == last
    assert info["configuration"] == ".X..X...X.."
    assert reward == pytest.approx(10.0 * info["velocity"] + 0.33 * 3)
    assert obs[:11].sum() == 3 and obs[11:22].sum() == 2 and obs[22] == 0.0


@pytest.mark.parametrize("overrides", [["mask=center2"], ["budget=3", "mask=center3"]])
def test_batched_vecenv_gives_the_same_transitions_as_dummy_vecenv(overrides):
    # exploring starts draw from different generators in the two; everything else must agree
    same = [*overrides, *SHORT, "env.n_envs=5", "env.horizon=4", "env.exploring_starts=0"]
    cfg = compose(same)
    problem = Problem.from_cfg(cfg)
    batched = make_vec_env(cfg, problem)
    dummy = make_vec_env(compose([*same, "env.vectorized=false"]), problem)
    rng = np.random.default_rng(1)
    np.testing.assert_array_equal(batched.reset(), dummy.reset())
    for _ in range(13):  # crosses several episode ends
        masks = batched.action_masks()
        from sb3_contrib.common.maskable.utils import get_action_masks

        np.testing.assert_array_equal(masks, get_action_masks(dummy))
        if batched.action_space.shape == ():  # placement: a random allowed pick per copy
            actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        else:
            actions = rng.integers(0, 2, (5, 11)) * masks.reshape(5, 11, 2)[:, :, 1]
        a, b = batched.step(actions), dummy.step(actions)
        for left, right in zip(a[:3], b[:3]):
            np.testing.assert_array_equal(left, right)
        for info_a, info_b in zip(a[3], b[3]):
            for key in ("configuration", "velocity", "TimeLimit.truncated", "terminal_observation"):
                assert (key in info_a) == (key in info_b)
                if key in info_a:
                    np.testing.assert_array_equal(info_a[key], info_b[key])
            if "episode" in info_a:
                assert (
                    info_a["episode"]["r"] == info_b["episode"]["r"]
                    and info_a["episode"]["l"] == info_b["episode"]["l"]
                )


def test_exploring_starts_begin_with_one_allowed_pick_and_are_seeded(short_model):
    from wormopt.env.placement import PlacementCore

    def starts(seed, budget=4, p=0.5):
        core = PlacementCore(
            short_model,
            Constraint(11, budget=budget, masked=frozenset({6, 7})),
            Reward(),
            400,
            exploring_starts=p,
            seed=seed,
        )
        allowed_first = core.action_masks()[0].copy()
        core.reset(np.arange(400))
        return core, allowed_first

    core, allowed = starts(0)
    picked = core.chosen.sum(axis=1)
    assert set(picked) == {0, 1} and 160 < picked.sum() < 240  # about half, one pick each
    rows = np.flatnonzero(picked)
    assert allowed[core.last[rows]].all() and (core.remaining[rows] == 3).all()
    assert not core.chosen[:, [5, 6]].any()  # never a masked segment
    np.testing.assert_array_equal(core.chosen, starts(0)[0].chosen)  # same seed, same starts
    assert not np.array_equal(core.chosen, starts(1)[0].chosen)
    assert starts(0, budget=1)[0].chosen.sum() == 0  # one pick would end the episode: no exploring start
    env = PlacementEnv(short_model, Constraint(11, budget=3))  # evaluation env: the true start
    env.reset(seed=0)
    assert env.core.chosen.sum() == 0
