"""Pretraining across a family: the padded observation and masks, rewards v / v_full with their cost counted, a
policy that reads a problem the same padded or not, an exact resume, and bad input refused before a run dir."""

import json
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from settings import SHORT, TINY, interrupt_at
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.problem_family import DesignProblem, PretrainReward
from wormopt.design.policy import FamilyPolicy, logits
from wormopt.env.family import FEATURES, N_FEATURES, FamilyCore, Task
from wormopt.mcap import read_messages
from wormopt.model.params import WormModel
from wormopt.record.life import is_alive
from wormopt.runs import pretrain_task
from wormopt.simulator.engine import Simulator
from wormopt.training.two_rate import TwoRateMaskablePPO

BASE = WormModel().with_(sim={"warmup_cycles": 1, "measure_cycles": 1})
SMALL = DesignProblem(6, 2, (3,), 1.0, 1.335, 0.3)  # segments 1, 2, 4, 5, 6 free
LARGER = DesignProblem(9, 3, (), 2.0, 1.335, 0.3, mu=0.5)
PRETRAIN = [*TINY, "pretrain.pool=3", "problems.n_segments=[6,9]", "problems.masked=[0,1]"]


def core_of(*problems, n=4, n_max=10, seed=0):
    return FamilyCore([Task.of(p, BASE) for p in problems], n, n_max, seed=seed)


def test_absent_segments_are_zero_in_every_channel_and_never_pickable():
    core = core_of(SMALL, LARGER)
    core.reset(np.arange(4))
    core.task[:] = [0, 1, 0, 1]  # one copy of each problem per pair
    core.budget[:] = core.remaining[:] = [2, 3, 2, 3]
    obs = core.observe().reshape(4, N_FEATURES, 10)
    masks = core.action_masks()
    assert obs.shape == (4, len(FEATURES), 10) and np.all(obs[[0, 2], :, 6:] == 0) and np.all(obs[[1, 3], :, 9:] == 0)
    # N = 6, segment 3 masked, k = 2: segment 6 cannot be the first pick
    assert masks[0].tolist() == [1, 1, 0, 1, 1, 0, 0, 0, 0, 0]
    assert masks[1].tolist() == [True] * 7 + [False] * 3  # 9 segments, 3 picks: the last two cannot start
    channel = {name: obs[:, i] for i, name in enumerate(FEATURES)}
    assert channel["present"][0].tolist() == [1] * 6 + [0] * 4 and channel["masked"][0, 2] == 1
    assert channel["friction"][1, 0] == pytest.approx(0.5 / 0.4) and channel["waves"][1, 8] == 2.0
    assert channel["phase_sin"][1, 1] == pytest.approx(np.sin(2 * np.pi * 2 / 9))


def test_random_episodes_make_exactly_k_allowed_picks_and_are_paid_v_over_v_full():
    core = core_of(SMALL, LARGER, n=6, seed=3)
    core.reset(np.arange(6))
    rng = np.random.default_rng(1)
    done = 0
    while done < 20:
        masks = core.action_masks()
        result = core.step(np.array([rng.choice(np.flatnonzero(m)) for m in masks]))
        assert not result.invalid.any() and not result.truncated.any()
        for b in np.flatnonzero(result.terminated):
            task = core.tasks[core.task[b]]
            n = task.model.n
            picked = result.active[b, :n]
            assert picked.sum() == task.problem.budget and not picked[list(np.array(task.problem.masked) - 1)].any()
            assert not result.active[b, n:].any()
            sim = Simulator(task.model, task.constraint.mask_vector())
            v, v_full = sim.steady_state(np.array([picked, ~task.constraint.mask_vector()])).velocity
            assert result.velocity[b] == v and result.reward[b] == np.float32(v / max(v_full, 0.005))
            done += 1
        core.reset(np.flatnonzero(result.terminated))
    # every distinct configuration once per problem, the full activation of each problem met included
    assert core.evaluations == sum(len(t.cache.values) for t in core.tasks) and core.problems_met == 2
    assert core.cycles == 2 * core.evaluations  # SHORT settings: two gait cycles per configuration


def test_reward_best_pays_v_over_the_best_met_so_far_simulates_no_full_activation_and_resumes():
    core = FamilyCore([Task.of(p, BASE) for p in (SMALL, LARGER)], 6, 10, seed=3, reward=PretrainReward.best)
    core.reset(np.arange(6))
    rng = np.random.default_rng(1)
    best = {0: 0.0, 1: 0.0}
    done = 0
    while done < 20:
        masks = core.action_masks()
        result = core.step(np.array([rng.choice(np.flatnonzero(m)) for m in masks]))
        ended = np.flatnonzero(result.terminated)
        for p in {int(core.task[b]) for b in ended}:  # this step's configurations count towards the scale
            best[p] = max(best[p], *(float(result.velocity[b]) for b in ended if core.task[b] == p))
        for b in ended:
            task = core.tasks[core.task[b]]
            picked = result.active[b, : task.model.n]
            (v,) = Simulator(task.model, task.constraint.mask_vector()).steady_state(picked[None]).velocity
            p = int(core.task[b])
            assert result.velocity[b] == v and result.reward[b] == np.float32(v / max(best[p], 0.005))
            done += 1
        core.reset(ended)
    assert [t.best for t in core.tasks] == [best[0], best[1]] and max(best.values()) > 0.005
    # only the episodes' configurations were simulated: no full activation
    assert all(t.full is None for t in core.tasks) and core.evaluations == sum(len(t.cache.values) for t in core.tasks)
    # a resumed run's scale is the same, derived from the cached velocities the checkpoint holds
    again = FamilyCore([Task.of(p, BASE) for p in (SMALL, LARGER)], 6, 10, seed=3, reward=PretrainReward.best)
    again.set_extra_state(core.extra_state())
    assert [t.best for t in again.tasks] == [best[0], best[1]] and again.evaluations == core.evaluations


def test_a_policy_gives_the_same_logits_and_value_padded_or_not():
    th.manual_seed(0)
    space = gym.spaces.Box(-np.inf, np.inf, (N_FEATURES * 20,), np.float32)
    policy = FamilyPolicy(space, gym.spaces.Discrete(20), lambda _: 1e-3)
    out = []
    for n_max in (9, 20):
        core = core_of(LARGER, n=2, n_max=n_max)
        core.reset(np.arange(2))
        core.pick(np.array([0, 4]))
        obs, masks = th.as_tensor(core.observe()), th.as_tensor(core.action_masks())
        out.append((logits(policy, obs, masks)[:, :9], policy.predict_values(obs).detach()))
    (padded, v_padded), (alone, v_alone) = out[1], out[0]
    # not allowed: taken, behind the pick, or leaving no room for the picks left (2 + 6 segments)
    assert th.equal(th.isinf(padded), th.isinf(alone)) and th.isinf(padded).sum() == 2 + 6
    assert th.allclose(padded.nan_to_num(neginf=0), alone.nan_to_num(neginf=0), atol=1e-6)
    assert th.allclose(v_padded, v_alone, atol=1e-6) and not th.allclose(padded[0, 1:], padded[0, 1])


def params(run_dir):
    return TwoRateMaskablePPO.load(run_dir / "model.zip", device="cpu").policy.state_dict()


def test_an_interrupted_pretraining_resumes_to_the_uninterrupted_numbers(tmp_path):
    whole = pretrain_task.run(compose(PRETRAIN), tmp_path / "whole", progress=False).to_json()
    cut = pretrain_task.run(compose(PRETRAIN), tmp_path / "cut", callbacks=[interrupt_at(3)], progress=False).to_json()
    assert cut["status"] == "interrupted" and cut["timesteps"] == 64 and cut["policy"] is None
    resumed = pretrain_task.run(
        compose([*PRETRAIN, f"resume={tmp_path / 'cut'}"]), tmp_path / "cut", progress=False
    ).to_json()
    assert whole["status"] == resumed["status"] == "done" and whole["timesteps"] == resumed["timesteps"] == 96
    for key in ("evaluations", "cycles", "problems_met", "best_episode", "mean_return_last"):
        assert whole[key] == resumed[key]
    assert whole["evaluations"] > 0 and whole["cycles"] == 2 * whole["evaluations"] and whole["pool"] == 3
    pw, pr = params(tmp_path / "whole"), params(tmp_path / "cut")
    assert all(th.equal(pw[k], pr[k]) for k in pw)
    for topic in ("/train/episode", "/train/update"):
        a, b = (read_messages(tmp_path / d / "training.mcap", topic) for d in ("whole", "cut"))
        assert a == b and len(a) > 0
    configs = {m["configuration"] for _, _, m in read_messages(tmp_path / "whole" / "training.mcap", "/train/episode")}
    assert all(len(c) == 9 for c in configs)  # padded to the family's largest N


def test_a_killed_pretraining_is_dead_and_resumes_through_the_cli(tmp_path):
    run_dir = tmp_path / "killed"
    args = [*PRETRAIN, "ppo.total_timesteps=320", f"hydra.run.dir={run_dir}"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "wormopt.cli.main", "pretrain", *args],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 240
    while time.time() < deadline:
        try:
            if json.loads((run_dir / "result.json").read_text()).get("timesteps", 0) >= 64:
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    assert json.loads((run_dir / "result.json").read_text())["status"] == "running" and not is_alive(run_dir)
    out = CliRunner().invoke(app, ["pretrain", f"resume={run_dir}"])
    assert out.exit_code == 0, out.output
    record = json.loads((run_dir / "result.json").read_text())
    assert record["status"] == "done" and record["timesteps"] == 320 and (run_dir / "model.zip").is_file()


@pytest.mark.parametrize(
    "args, words",
    [
        (["budget=3"], "pretrain draws budgets and masks from problems=..."),
        (["pretrain.pool=0"], "pretrain.pool=0 must be >= 1"),
        (["ppo.batch_size=0"], "ppo.batch_size=0 must be > 0"),
        (["problems=nowhere"], "unknown problems 'nowhere'"),
        (["pretrain.reward=magic"], "pretrain.reward='magic' is unknown: choose one of full, best"),
    ],
)
def test_bad_pretrain_input_is_one_line_exit_2_and_no_run_dir(tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["pretrain", *SHORT, *args], prog_name="wormopt")
    assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_a_steps_terminal_configurations_are_simulated_in_one_call_per_problem():
    one_pick = [DesignProblem(6, 1, (), 1.0, 1.335, 0.3), DesignProblem(9, 1, (2,), 2.0, 1.335, 0.3)]
    core = core_of(*one_pick, n=8, seed=0)
    calls = []
    for p, task in enumerate(core.tasks):
        simulate = task.cache.simulator.steady_state
        task.cache.simulator.steady_state = lambda active, p=p, simulate=simulate: (
            calls.append((p, len(active))) or (simulate(active))
        )
    core.reset(np.arange(8))
    core.task[:] = [0, 1, 0, 1, 0, 1, 0, 1]
    result = core.step(np.array([0, 0, 1, 2, 2, 3, 3, 4]))  # budget 1: every copy ends its episode here
    assert result.terminated.all() and not result.invalid.any()
    # one call per problem: its four new configurations and its full activation together
    assert sorted(calls) == [(0, 4 + 1), (1, 4 + 1)] and core.evaluations == 10
