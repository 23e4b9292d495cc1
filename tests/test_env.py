"""The environments: API checks, masks honoured, batched VecEnv equal to DummyVecEnv of single envs."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import wormopt.env  # noqa: F401 - registers the envs
from wormopt.config.compose import compose
from wormopt.config.resolve import EnvSpec, Problem
from wormopt.env.factory import make_vec_env
from wormopt.env.paper import EarthwormEnv
from wormopt.env.placement import PlacementEnv
from wormopt.errors import ConfigError
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.model.params import WormModel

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
    env = EarthwormEnv(short_model, Constraint(11), Objective(10.0, 0.33))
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
    batched = make_vec_env(EnvSpec.from_cfg(cfg), problem)
    dummy = make_vec_env(EnvSpec.from_cfg(compose([*same, "env.vectorized=false"])), problem)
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
            Objective(),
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


def test_gym_make_takes_plain_keywords_and_has_no_default_budget():
    short = {"sim": {"warmup_cycles": 1, "measure_cycles": 1}}
    env = gym.make("wormopt/EarthwormPlacement-v0", budget=3, mask=[6, 7], n_segments=11, alpha=5.0, **short)
    obs, _ = env.reset(seed=0)
    assert obs[11:22].tolist() == [0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0] and obs[22] == pytest.approx(3 / 11)
    assert not env.unwrapped.action_masks()[[5, 6]].any()
    for pick in (0, 1):
        env.step(pick)
    _, reward, terminated, truncated, info = env.step(2)
    assert terminated and not truncated and info["configuration"] == "XXX........"
    assert reward == pytest.approx(5.0 * info["velocity"] + 0.33 * 3, rel=1e-6)
    with pytest.raises(ConfigError, match="the placement env needs a budget"):
        gym.make("wormopt/EarthwormPlacement-v0")
    with pytest.raises(ConfigError, match="either model= or plain"):
        PlacementEnv(WormModel(), budget=2, n_segments=11)
    with pytest.raises(ConfigError, match="budget=12 is out of range"):
        gym.make("wormopt/EarthwormPlacement-v0", budget=12)
    paper = gym.make("wormopt/Earthworm-v0", mask=[1], n_segments=6, horizon=3, **short)
    paper.reset(seed=0)
    assert paper.unwrapped.action_masks().reshape(6, 2)[:, 1].tolist() == [False] + [True] * 5
    ends = [paper.step(np.ones(6, int))[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]  # truncated after horizon = 3 periods


@pytest.mark.parametrize("n", [4, 20, 40])
def test_envs_have_spaces_masks_and_time_limits_for_n_segments(n):
    short = {"sim": {"warmup_cycles": 1, "measure_cycles": 1}}
    paper = EarthwormEnv(n_segments=n, mask=[2], horizon=2, **short)
    obs, _ = paper.reset(seed=0)
    assert paper.observation_space.shape == obs.shape == (2 * (n + 1) + 1,)
    assert paper.action_space.nvec.tolist() == [2] * n and paper.action_masks().shape == (2 * n,)
    obs, reward, _, truncated, info = paper.step(np.ones(n, int))
    assert info["invalid_action"] and info["configuration"] == "X." + "X" * (n - 2)
    assert reward == pytest.approx(10.0 * info["velocity"] + 0.33 * (n - 1), rel=1e-5, abs=1e-5)
    assert abs(obs[: n + 1].sum()) < 1e-6 and not truncated and paper.step(np.zeros(n, int))[3]
    place = PlacementEnv(n_segments=n, budget=2, mask=[n], **short)
    obs, _ = place.reset(seed=0)
    assert place.observation_space.shape == obs.shape == (2 * n + 1,) and place.action_space.n == n
    assert place.time_limit == n and np.flatnonzero(place.action_masks()).tolist() == list(range(n - 2))
    for step in range(1, n + 1):  # a masked pick is ignored every time: truncated after N steps
        _, _, terminated, truncated, info = place.step(n - 1)
        assert info["invalid_action"] and not terminated and truncated == (step == n)
    place.reset()
    place.step(0)
    _, reward, terminated, _, info = place.step(n - 2)
    assert terminated and info["configuration"] == "X" + "." * (n - 3) + "X."
    assert reward == pytest.approx(10.0 * info["velocity"] + 0.33 * 2, rel=1e-6)


def test_vec_env_state_holds_the_running_episode_statistics_for_exact_resume():
    cfg = compose([*SHORT, "budget=3", "env.n_envs=3", "env.exploring_starts=0.5"])
    problem = Problem.from_cfg(cfg)
    first, second = make_vec_env(EnvSpec.from_cfg(cfg), problem), make_vec_env(EnvSpec.from_cfg(cfg), problem)
    first.seed(7)
    first.reset()
    second.reset()
    first.step(np.array([0, 1, 2]))
    state = first.get_state()
    assert state["episode_lengths"].tolist() == [1, 1, 1] and state["episode_returns"].dtype == np.float64
    assert {"chosen", "last", "remaining", "budget", "steps", "rng"} <= set(state)
    second.set_state(state)
    for _ in range(3):  # every copy finishes its episode, whatever its start
        masks = first.action_masks()
        np.testing.assert_array_equal(masks, second.action_masks())
        actions = masks.argmax(axis=1)
        (oa, ra, da, ia), (ob, rb, db, ib) = first.step(actions), second.step(actions)
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(da, db)
        for a, b in zip(ia, ib):
            assert ("episode" in a) == ("episode" in b)
            if "episode" in a:
                assert (a["episode"]["r"], a["episode"]["l"]) == (b["episode"]["r"], b["episode"]["l"])
    assert first.get_state()["episode_count"] == second.get_state()["episode_count"] >= 3  # all finished once
