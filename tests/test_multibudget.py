"""One placement policy across budgets (env.budgets): seeded budget draws that resume exactly, every
episode within its own budget and mask, and the per-budget evaluation of a tiny run."""

import json
from math import comb

import numpy as np
import pytest
import torch as th
from settings import SHORT, TINY, interrupt_at

from wormopt.config.compose import compose
from wormopt.config.resolve import EnvSpec, Problem
from wormopt.env.factory import make_single_env, make_vec_env
from wormopt.env.placement import PlacementCore, check_budgets
from wormopt.errors import ConfigError
from wormopt.mcap import read_messages
from wormopt.model.constraint import Constraint
from wormopt.model.objective import Objective
from wormopt.runs import train_task
from wormopt.simulator import oracle
from wormopt.training.learned import learned_configuration
from wormopt.training.two_rate import TwoRateMaskablePPO

MULTI = [*TINY, "env.budgets=[1,2,3]", "mask=center2"]


def test_budget_draw_is_seeded_covers_the_list_and_resumes_exactly(short_model):
    def core(seed):
        return PlacementCore(
            short_model, Constraint(11), Objective(), 300, exploring_starts=0.5, seed=seed, budgets=[1, 3, 5]
        )

    a, b = core(0), core(0)
    a.reset(np.arange(300))
    b.reset(np.arange(300))
    counts = [int((a.budget == k).sum()) for k in (1, 3, 5)]
    assert sum(counts) == 300 and min(counts) > 70  # uniform: 100 each expected
    np.testing.assert_array_equal(a.budget, b.budget)
    other = core(1)
    other.reset(np.arange(300))
    assert not np.array_equal(a.budget, other.budget)
    # the remaining budget starts at k, or k - 1 after an exploring start (never for k = 1)
    picked = a.chosen.sum(axis=1)
    np.testing.assert_array_equal(a.remaining, a.budget - picked)
    assert not picked[a.budget == 1].any() and picked[a.budget > 1].any()
    cfg = compose([*SHORT, "env.budgets=[1,3,5]", "env.n_envs=6"])
    first, second = (
        make_vec_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg)),
        make_vec_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg)),
    )
    first.reset()
    second.reset()
    first.step(first.action_masks().argmax(axis=1))
    second.set_state(first.get_state())
    for _ in range(12):  # several episode ends: every redraw the same
        actions = first.action_masks().argmax(axis=1)
        np.testing.assert_array_equal(first.step(actions)[0], second.step(actions)[0])
        np.testing.assert_array_equal(first.venv.core.budget, second.venv.core.budget)


def test_every_episode_keeps_its_own_budget_and_mask():
    cfg = compose([*SHORT, "env.budgets=[1,2,4,9]", "mask=center2", "env.n_envs=8"])
    env = make_vec_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg))
    env.reset()
    rng = np.random.default_rng(0)
    finished = {1: 0, 2: 0, 4: 0, 9: 0}
    for _ in range(60):
        masks = env.action_masks()
        assert not masks[:, [5, 6]].any()
        budgets = env.venv.core.budget.copy()  # the episode's k, before a finished copy is reset
        _, rewards, dones, infos = env.step(np.array([rng.choice(np.flatnonzero(m)) for m in masks]))
        for b in np.flatnonzero(dones):
            config = infos[b]["configuration"]
            assert config.count("X") == budgets[b] and config[5:7] == ".."
            assert rewards[b] == pytest.approx(10.0 * infos[b]["velocity"] + 0.33 * budgets[b], rel=1e-6)
            finished[int(budgets[b])] += 1
    assert all(n > 0 for n in finished.values())


@pytest.mark.parametrize(
    "args, words",
    [
        (["env.budgets=[1,2]", "budget=3"], "env.budgets=[1, 2] and budget=3: set one of them"),
        (["env.budgets=[1,10]", "mask=center2"], "env.budgets=[1, 10] must be distinct budgets in 1..9"),
        (["env.budgets=[2,2]"], "must be distinct budgets in 1..11"),
        (["env.budgets=[2]", "env.kind=paper"], "env.kind=paper cannot hold an exact budget"),
    ],
)
def test_bad_budget_lists_are_one_line_config_errors(args, words):
    with pytest.raises(ConfigError) as error:
        cfg = compose(args)
        spec = EnvSpec.from_cfg(cfg)
        check_budgets(spec.kind, Problem.from_cfg(cfg).constraint, spec.budgets)
    assert words in str(error.value) and "\n" not in str(error.value)


def run(tmp_path, name, *overrides, callbacks=()):
    return train_task.run(compose([*MULTI, *overrides]), tmp_path / name, callbacks=callbacks, progress=False).to_json()


def test_a_multi_budget_run_evaluates_each_budget_against_its_oracle(tmp_path):
    result = run(tmp_path, "multi")
    assert result["status"] == "done" and result["budgets"] == [1, 2, 3]
    rows = result["per_budget"]
    assert [r["budget"] for r in rows] == [1, 2, 3]
    model = Problem.from_cfg(compose(MULTI)).model
    for row in rows:
        k = row["budget"]
        table = oracle.enumerate_velocities(model, Constraint(11, k, frozenset({6, 7})))
        assert row["config"].count("X") == k and row["config"][5:7] == ".."
        assert row["velocity_mps"] == table.velocities()[row["config"]]
        assert (row["oracle_config"], row["oracle_velocity_mps"]) == table.optimum()
        assert row["gap_mps"] == pytest.approx(row["oracle_velocity_mps"] - row["velocity_mps"])
        assert row["reached_optimum"] == (row["config"] == row["oracle_config"] or row["gap_mps"] <= 0.0005)
    assert result["budgets_at_optimum"] == sum(r["reached_optimum"] for r in rows)
    assert 0 < result["evaluations"] <= comb(9, 1) + comb(9, 2) + comb(9, 3)
    evals = read_messages(tmp_path / "multi" / "training.mcap", "/train/eval")
    assert [(m["timesteps"], m["budget"]) for _, _, m in evals] == [(t, k) for t in (32, 64, 96) for k in (1, 2, 3)]
    assert [m["configuration"] for _, _, m in evals[-3:]] == [r["config"] for r in rows]
    on_disk = json.loads((tmp_path / "multi" / "result.json").read_text())
    assert on_disk["per_budget"] == rows
    # the batched rollout of all budgets picks what sb3-contrib's masked evaluation picks, budget by budget
    cfg, policy = compose(MULTI), TwoRateMaskablePPO.load(tmp_path / "multi" / "model.zip", device="cpu")
    for row in rows:
        env = make_single_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg), budget=row["budget"])
        assert learned_configuration(policy, env)[0] == row["config"]


def test_an_interrupted_multi_budget_run_resumes_exactly(tmp_path):
    whole = run(tmp_path, "whole")
    assert run(tmp_path, "cut", callbacks=[interrupt_at(3)])["status"] == "interrupted"
    resumed = train_task.run(
        compose([*MULTI, f"resume={tmp_path / 'cut'}"]), tmp_path / "cut", progress=False
    ).to_json()
    assert resumed["status"] == "done" and resumed["timesteps"] == 96
    for key in ("per_budget", "budgets_at_optimum", "timesteps_to_optimum", "best_episode"):
        assert resumed[key] == whole[key]
    load = [
        TwoRateMaskablePPO.load(tmp_path / n / "model.zip", device="cpu").policy.state_dict() for n in ("whole", "cut")
    ]
    assert all(th.equal(load[0][k], load[1][k]) for k in load[0])
    for topic in ("/train/episode", "/train/eval"):
        assert read_messages(tmp_path / "whole" / "training.mcap", topic) == read_messages(
            tmp_path / "cut" / "training.mcap", topic
        )


def test_gym_make_with_budgets_draws_k_from_its_seeded_generator():
    import gymnasium as gym

    import wormopt.env  # noqa: F401 - registers the envs

    env = gym.make("wormopt/EarthwormPlacement-v0", budgets=[2, 5], mask=[6, 7])

    def drawn(seed):
        obs, _ = env.reset(seed=seed)
        ks = [round(float(obs[22]) * 11)]
        ks += [round(float(env.reset()[0][22]) * 11) for _ in range(39)]
        return ks

    ks = drawn(3)
    # the first pick must leave k - 1 free segments after it: 9 free, so 9 - (k - 1) first picks
    assert env.unwrapped.core.budget[0] == ks[-1] and env.unwrapped.action_masks().sum() == 9 - (ks[-1] - 1)
    assert set(ks) == {2, 5} and 10 < ks.count(2) < 30
    assert ks == drawn(3) and ks != drawn(4)
