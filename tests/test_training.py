"""Training: two learning rates, masks, determinism, exact resume, and what a run writes."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch as th
from settings import TINY, interrupt_at, train_tiny
from stable_baselines3.common.callbacks import BaseCallback
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.mcap import read_messages, recover
from wormopt.model import configuration
from wormopt.runs import train_task
from wormopt.simulator.engine import Simulator
from wormopt.training import two_rate
from wormopt.training.callbacks import NS_PER_TIMESTEP
from wormopt.training.two_rate import TwoRateMaskablePPO

run = train_tiny


def params(run_dir):
    return TwoRateMaskablePPO.load(run_dir / "model.zip", device="cpu").policy.state_dict()


def test_actor_and_critic_keep_their_own_learning_rates(tmp_path):
    result = run(tmp_path, "lr", "budget=2")
    assert result["status"] == "done" and result["timesteps"] == 96
    groups = TwoRateMaskablePPO.load(tmp_path / "lr" / "model.zip", device="cpu").policy.optimizer.param_groups
    assert [(g["name"], g["lr"]) for g in groups] == [("actor", 1e-3), ("critic", 1e-2)]
    updates = read_messages(tmp_path / "lr" / "training.mcap", "/train/update")
    assert len(updates) == 3  # 96 timesteps / (4 envs x 8 steps)
    assert all(
        m["metrics"]["train/learning_rate"] == 1e-3 and m["metrics"]["train/critic_learning_rate"] == 1e-2
        for _, _, m in updates
    )


class RecordActions(BaseCallback):
    def __init__(self):
        super().__init__()
        self.actions, self.invalid = [], 0

    def _on_step(self):
        self.actions.append(np.array(self.locals["actions"]))
        self.invalid += sum(info["invalid_action"] for info in self.locals["infos"])
        return True


@pytest.mark.parametrize("overrides", [["mask=center3"], ["budget=3", "mask=center2"]])
def test_a_masked_action_is_never_taken(tmp_path, overrides):
    recorder = RecordActions()
    run(tmp_path, "mask", *overrides, callbacks=[recorder])
    actions = np.concatenate(recorder.actions)
    assert recorder.invalid == 0 and len(actions) == 96
    masked = [4, 5, 6] if "mask=center3" in overrides else [5, 6]
    if actions.ndim == 2:  # paper: per-segment bits
        assert actions[:, masked].sum() == 0 and actions.sum() > 0
    else:  # placement: picked segment indices
        assert not set(actions.tolist()) & set(masked)


def test_same_seed_same_numbers_other_seed_other_numbers(tmp_path):
    a, b = run(tmp_path, "a", "seed=3"), run(tmp_path, "b", "seed=3")
    run(tmp_path, "c", "seed=4")
    for key in ("config", "velocity_mps", "oracle_velocity_mps", "gap_mps", "best_episode", "timesteps"):
        assert a[key] == b[key]
    pa, pb, pc = params(tmp_path / "a"), params(tmp_path / "b"), params(tmp_path / "c")
    assert all(th.equal(pa[k], pb[k]) for k in pa) and not all(th.equal(pa[k], pc[k]) for k in pa)
    episodes = [read_messages(tmp_path / n / "training.mcap", "/train/episode") for n in ("a", "b")]
    assert episodes[0] == episodes[1] and len(episodes[0]) == 96 // 4


@pytest.mark.parametrize("overrides", [["mask=center5"], ["budget=3"], ["budget=3", "ppo.policy=segments"]])
def test_multi_tensor_optimizer_steps_train_the_single_tensor_steps_weights_bit_for_bit(
    tmp_path, monkeypatch, overrides
):
    multi = run(tmp_path, "foreach", *overrides, "ppo.total_timesteps=192")
    monkeypatch.setattr(two_rate, "OPTIMIZER_DEFAULTS", {"foreach": False})
    single = run(tmp_path, "single", *overrides, "ppo.total_timesteps=192")
    optimizers = {
        n: TwoRateMaskablePPO.load(tmp_path / n / "model.zip").policy.optimizer for n in ("foreach", "single")
    }
    assert [g["foreach"] for g in optimizers["foreach"].param_groups] == [True, True]
    assert [g["foreach"] for g in optimizers["single"].param_groups] == [False, False]
    # 192 / (4 envs x 8 steps) = 6 updates, each 2 epochs of 2 batches
    assert all(int(s["step"]) == 6 * 2 * 2 for o in optimizers.values() for s in o.state.values())
    pf, ps = params(tmp_path / "foreach"), params(tmp_path / "single")
    assert all(th.equal(pf[k], ps[k]) for k in pf)
    for key in ("config", "velocity_mps", "best_episode", "timesteps"):
        assert multi[key] == single[key]


@pytest.mark.parametrize("overrides", [[], ["budget=3"]])
def test_interrupted_run_resumes_exactly(tmp_path, overrides):
    whole = run(tmp_path, "whole", *overrides)
    stopped = run(tmp_path, "cut", *overrides, callbacks=[interrupt_at(3)])
    assert stopped["status"] == "interrupted" and stopped["timesteps"] == 64
    assert json.loads((tmp_path / "cut" / "result.json").read_text())["status"] == "interrupted"
    resumed = train_task.run(
        compose([*TINY, *overrides, f"resume={tmp_path / 'cut'}"]), tmp_path / "cut", progress=False
    ).to_json()
    assert resumed["status"] == "done" and resumed["timesteps"] == whole["timesteps"] == 96
    pw, pr = params(tmp_path / "whole"), params(tmp_path / "cut")
    assert all(th.equal(pw[k], pr[k]) for k in pw)
    for key in ("config", "velocity_mps", "best_episode"):
        assert whole[key] == resumed[key]
    assert whole["timesteps_to_optimum"] == resumed["timesteps_to_optimum"]
    for topic in ("/train/episode", "/train/eval"):
        assert read_messages(tmp_path / "whole" / "training.mcap", topic) == read_messages(
            tmp_path / "cut" / "training.mcap", topic
        )


def test_train_command_writes_model_result_and_mcap(tmp_path):
    run_dir = tmp_path / "t"
    out = CliRunner().invoke(app, ["train", "budget=4", *TINY, f"hydra.run.dir={run_dir}"], prog_name="wormopt")
    assert out.exit_code == 0, out.output
    result = json.loads((run_dir / "result.json").read_text())
    for key in (
        "status",
        "constraint",
        "config",
        "velocity_mps",
        "oracle_config",
        "oracle_velocity_mps",
        "gap",
        "timesteps",
        "wall_s",
        "seed",
        "versions",
        "git_commit",
    ):
        assert key in result
    assert result["constraint"] == "budget=4" and result["config"].count("X") == 4
    assert result["gap"] == pytest.approx(1 - result["velocity_mps"] / result["oracle_velocity_mps"])
    fresh = Simulator(Problem.from_cfg(compose(TINY)).model).steady_state(
        configuration.parse(result["config"], 11)[None]
    )
    assert result["velocity_mps"] == float(fresh.velocity[0])  # docs/model.md §4, simulated again
    assert result["power_w"] == float(fresh.power_w[0]) and result["abs_power_w"] == float(fresh.abs_power_w[0])
    assert (run_dir / "model.zip").is_file() and any((run_dir / "tb").rglob("events.out.tfevents*"))
    topics = {t for t, _, _ in read_messages(run_dir / "training.mcap")}
    assert topics == {
        "/train/update",
        "/train/episode",
        "/train/eval",
        "/worm/state",
        "/worm/segments",
        "/worm/forces",
        "/worm/scene",
    }
    evals = read_messages(run_dir / "training.mcap", "/train/eval")
    assert [m["timesteps"] for _, _, m in evals] == [32, 64, 96]
    assert evals[-1][2]["configuration"] == result["config"] and evals[-1][2]["velocity_mps"] == result["velocity_mps"]
    reached = [m["timesteps"] for _, _, m in evals if m["reached_optimum"]]
    assert result["timesteps_to_optimum"] == (reached[0] if reached else None)
    state = read_messages(run_dir / "training.mcap", "/worm/state")
    assert len(state) == 150 and state[0][1] == 96 * 1_000_000  # after the training clock
    assert result["config"] in out.output


@pytest.mark.parametrize(
    "args, words",
    [
        (["env.kind=paper", "budget=3"], "env.kind=paper cannot hold an exact budget"),
        (["env.kind=placement"], "env.kind=placement needs budget=k"),
        (["env.kind=magic"], "env.kind='magic' is unknown"),
        (["ppo.batch_size=0"], "ppo.batch_size=0 must be > 0"),
        (["ppo.gamma=1.5"], "ppo.gamma=1.5 must be in (0, 1]"),
        (["ppo.gae_lambda=-0.1"], "ppo.gae_lambda=-0.1 must be in [0, 1]"),
        (["env.horizon=0"], "env.horizon=0 must be >= 1"),
        (["env.control_period_cycles=0"], "env.control_period_cycles=0.0 must be > 0"),
        (["ppo.regularizer=magic"], "ppo.regularizer='magic' is unknown: choose one of entropy, log_barrier"),
        (["env.vectorized=false"], "env.vectorized=false cannot train: resume points need"),
        (["resume=/nonexistent/run"], "not a wormopt run directory"),
    ],
)
def test_train_bad_input_is_one_line_and_no_directory(tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["train", *args], prog_name="wormopt")
    assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_killed_run_is_incomplete_its_log_recovers_and_it_resumes(tmp_path):
    """The paper env killed mid-run (test_preemption resumes a placement run to its uninterrupted numbers)."""
    run_dir = tmp_path / "killed"
    args = [*TINY, "ppo.total_timesteps=100000", f"hydra.run.dir={run_dir}"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "wormopt.cli.main", "train", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.time() + 120
    part = run_dir / "training.mcap.part"
    while time.time() < deadline:  # until a resume point after some episodes reached the disk (not a fixed time)
        record = json.loads((run_dir / "result.json").read_text()) if (run_dir / "result.json").is_file() else {}
        if record.get("timesteps", 0) >= 64 and part.exists():
            if read_messages(recover(part, tmp_path / "probe.mcap").path, "/train/episode"):
                break
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed = json.loads((run_dir / "result.json").read_text())
    assert killed["status"] == "running" and killed["timesteps"] >= 64
    assert not (run_dir / "training.mcap").exists()
    report = recover(run_dir / "training.mcap.part", tmp_path / "rescued.mcap")
    rescued = read_messages(tmp_path / "rescued.mcap", "/train/episode")
    assert report.messages > 0 and rescued
    # resumed for one more update: the episodes up to the resume point are the killed life's, the rest new
    at = killed["timesteps"]
    out = CliRunner().invoke(app, ["train", f"resume={run_dir}", f"ppo.total_timesteps={at + 32}"], prog_name="wormopt")
    assert out.exit_code == 0, out.output
    resumed = json.loads((run_dir / "result.json").read_text())
    assert resumed["status"] == "done" and resumed["timesteps"] == at + 32
    episodes = read_messages(run_dir / "training.mcap", "/train/episode")
    kept = [e for e in rescued if e[1] <= at * NS_PER_TIMESTEP]
    assert kept and episodes[: len(kept)] == kept and len(episodes) == (at + 32) // 4
    assert not part.exists() and not list(run_dir.glob("training.resume-*"))  # the lives merged into one log


def test_regularizer_weight_anneals_linearly(tmp_path):
    run(tmp_path, "ent", "budget=2", "ppo.ent_coef=0.1", "ppo.ent_coef_final=0.0")
    updates = read_messages(tmp_path / "ent" / "training.mcap", "/train/update")
    seen = [(m["timesteps"], m["metrics"]["train/ent_coef"]) for _, _, m in updates]
    assert seen == [(ts, pytest.approx(0.1 * (1 - ts / 96))) for ts in (32, 64, 96)]
