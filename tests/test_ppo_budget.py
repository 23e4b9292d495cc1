"""PPO under a cap of evaluations: what training is charged, that it stops at the cap, and that the default
(a cap that never binds) leaves training exactly as it was."""

import csv
import io
import json

import numpy as np
import pytest
import torch as th
from settings import TINY, interrupt_at
from stable_baselines3.common.callbacks import BaseCallback
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.record.curves import ANYTIME_COLUMNS, SIMULATED_FILE
from wormopt.runs import train_task
from wormopt.simulator.cache import VelocityCache
from wormopt.training import budget as budgets
from wormopt.training.two_rate import TwoRateMaskablePPO


class KeepEnv(BaseCallback):
    """Keeps the training env, to read its cache after the run."""

    def _on_training_start(self):
        self.env = self.training_env

    def _on_step(self):
        return True


def run(tmp_path, name, *overrides, callbacks=()):
    keep = KeepEnv()
    cfg = compose([*TINY, *overrides])
    result = train_task.run(cfg, tmp_path / name, callbacks=[keep, *callbacks], progress=False).to_json()
    return result, keep.env


def curve(run_dir, name="anytime.csv"):
    return list(csv.DictReader(io.StringIO((run_dir / name).read_text())))


def test_placement_training_stops_at_the_cap_of_distinct_simulated_configurations(tmp_path):
    result, env = run(tmp_path, "cap", "budget=2", "method.max_evaluations=7")
    assert env.core.cache.simulated == 7  # the training env's cache: exactly the cap, not one more
    assert (result["status"], result["method"], result["stop"]) == ("done", "ppo", "max_evaluations")
    assert (result["evaluations"], result["cycles"], result["max_evaluations"]) == (7, 14, 7)  # 2 cycles each
    assert result["timesteps"] < 96 and result["config"].count("X") == 2  # still evaluated and answered
    rows = curve(tmp_path / "cap")
    assert list(rows[0]) == ANYTIME_COLUMNS and rows[-1]["evaluations"] == "7"
    assert rows[-1]["best_config"] == result["config"]
    assert float(rows[-1]["best_velocity_mps"]) == pytest.approx(result["velocity_mps"], rel=1e-8)
    # the best configuration simulated for a reward, a row per improvement: at least as good as the policy's
    found = curve(tmp_path / "cap", SIMULATED_FILE)
    assert list(found[0]) == ANYTIME_COLUMNS and 1 <= len(found) <= 7
    assert [int(r["evaluations"]) for r in found] == sorted({int(r["evaluations"]) for r in found})
    velocities = [float(r["best_velocity_mps"]) for r in found]
    assert velocities == sorted(set(velocities)) and velocities[-1] >= result["velocity_mps"] - 1e-12
    assert all(r["best_config"].count("X") == 2 for r in found)


def test_paper_training_charges_distinct_applied_configurations_and_control_periods(tmp_path):
    result, env = run(tmp_path, "paper", "method.max_evaluations=10")
    assert (result["status"], result["stop"]) == ("done", "max_evaluations")
    # the untrained policy applies a new configuration in every copy: two steps of 4 copies give 8; the third
    # step's 4 new ones would pass 10, so it is not simulated and training ends with 8 charged
    assert (result["timesteps"], result["evaluations"]) == (8, 8)
    # every timestep is one control period of one copy: one gait cycle at env.control_period_cycles=1
    assert result["cycles"] == result["timesteps"]
    half, _ = run(tmp_path, "half", "method.max_evaluations=100", "env.control_period_cycles=0.5")
    assert (half["stop"], half["cycles"]) == ("total_timesteps", 0.5 * half["timesteps"])
    assert half["evaluations"] <= half["timesteps"] == 96


def test_the_guard_simulates_only_what_fits_under_the_cap_then_raises():
    class Simulator:
        def __init__(self):
            self.rows = 0

        def steady_state(self, rows):
            self.rows += len(rows)
            return type("S", (), {"velocity": rows.sum(axis=1) * 0.01})()

    cache = VelocityCache(Simulator())
    b = budgets.EvaluationBudget("placement", 3, cycles_per_evaluation=10, control_period_cycles=1.0)
    capped = b._capped_velocities(cache.velocities)
    two = np.array([[1, 1, 0, 0], [1, 0, 1, 0]], bool)
    assert capped(np.concatenate([two, two])).tolist() == [0.02] * 4  # repeats in a batch cost once
    assert (b.evaluations, b.cycles, cache.simulated) == (2, 20, 2)
    with pytest.raises(budgets.CapReached):
        capped(np.array([[0, 1, 1, 0], [0, 0, 1, 1], [1, 0, 0, 1]], bool))
    # of the three new ones only the first in sorted order ('.' < 'X', the cache's order) fits and is simulated
    assert (b.evaluations, cache.simulated, b.stop, cache.simulator.rows) == (3, 3, "max_evaluations", 3)
    assert b.seen == {"XX..", "X.X.", "..XX"}
    # the simulated curve: the first batch's best (ties: the earlier row), then nothing better
    assert [(e, c, v, k) for e, c, _, v, k in b.simulated_rows] == [(2, 20, 0.02, "XX..")]


def test_the_simulated_curve_has_a_row_per_improvement_counted_after_its_batch():
    class Simulator:
        def steady_state(self, rows):  # velocity: 0.01 per active segment, minus 0.001 if the head is active
            return type("S", (), {"velocity": rows.sum(axis=1) * 0.01 - rows[:, 0] * 0.001})()

    cache = VelocityCache(Simulator())
    b = budgets.EvaluationBudget("placement", 100, cycles_per_evaluation=10, control_period_cycles=1.0)
    capped = b._capped_velocities(cache.velocities)
    capped(np.array([[1, 0, 0, 0], [0, 1, 0, 0]], bool))  # 0.009, 0.010: the second is the best
    capped(np.array([[0, 1, 0, 0], [0, 0, 1, 0]], bool))  # one new one, 0.010: not better, no row
    capped(np.array([[1, 1, 0, 0], [0, 0, 1, 1], [0, 1, 1, 0]], bool))  # 0.019, 0.020, 0.020: the first 0.020
    assert [(e, c, v, k) for e, c, _, v, k in b.simulated_rows] == [
        (2, 20, pytest.approx(0.01), ".X.."),
        (6, 60, pytest.approx(0.02), "..XX"),  # sorted new keys: '..XX' < '.XX.', both 0.020; the cache's order
    ]
    walls = [w for _, _, w, _, _ in b.simulated_rows]
    assert walls == sorted(walls) and walls[0] >= 0


def test_default_training_is_unchanged_by_its_cap_and_counts_what_it_simulated(tmp_path, monkeypatch):
    capped, env = run(tmp_path, "default", "budget=2")
    assert (capped["max_evaluations"], capped["stop"]) == (100000, "total_timesteps")
    assert capped["evaluations"] == env.core.cache.simulated and capped["cycles"] == 2 * capped["evaluations"]
    monkeypatch.setattr(budgets.EvaluationBudget, "guard", lambda self, env: None)  # the cap disabled
    free, _ = run(tmp_path, "free", "budget=2")
    keys = ("timesteps", "config", "velocity_mps", "gap", "timesteps_to_optimum", "best_episode")
    assert {k: capped[k] for k in keys} == {k: free[k] for k in keys}
    a, b = (
        TwoRateMaskablePPO.load(tmp_path / n / "model.zip", device="cpu").policy.state_dict()
        for n in ("default", "free")
    )
    assert all(th.equal(a[k], b[k]) for k in a)
    assert curve(tmp_path / "default")[-1]["evaluations"] == str(capped["evaluations"])


@pytest.mark.parametrize("overrides", [[], ["budget=3"]])
def test_a_resumed_run_is_charged_as_the_uninterrupted_one(tmp_path, overrides):
    whole, _ = run(tmp_path, "whole", *overrides)
    stopped, _ = run(tmp_path, "cut", *overrides, callbacks=[interrupt_at(3)])
    assert stopped["status"] == "interrupted" and 0 < stopped["evaluations"] < whole["evaluations"]
    saved = json.loads((tmp_path / "cut" / budgets.FILE).read_text())
    assert stopped["evaluations"] == len(saved["seen"])  # the cost at the resume point, like its timesteps
    resumed = train_task.run(
        compose([*TINY, *overrides, f"resume={tmp_path / 'cut'}"]), tmp_path / "cut", progress=False
    ).to_json()
    keys = ("evaluations", "cycles", "stop", "timesteps")
    assert {k: resumed[k] for k in keys} == {k: whole[k] for k in keys}
    without_wall = [
        [{k: v for k, v in r.items() if k != "wall_s"} for r in curve(tmp_path / n)] for n in ("whole", "cut")
    ]
    assert without_wall[0] == without_wall[1] and len(without_wall[0]) == 3  # one row per policy check
    if not overrides:  # the paper env: no configuration has a velocity of its own, so no simulated curve
        assert not (tmp_path / "whole" / SIMULATED_FILE).exists()
        return
    found = [
        [{k: v for k, v in r.items() if k != "wall_s"} for r in curve(tmp_path / n, SIMULATED_FILE)]
        for n in ("whole", "cut")
    ]
    assert found[0] == found[1] and len(found[0]) >= 1  # kept at the resume point, continued as before


def test_search_method_ppo_trains_like_train(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["search", "method=ppo", "budget=2", *TINY, "method.max_evaluations=5"])
    assert out.exit_code == 0, out.output
    (run_dir,) = (tmp_path / "runs" / "search").iterdir()
    result = json.loads((run_dir / "result.json").read_text())
    assert (result["command"], result["method"], result["evaluations"], result["stop"]) == (
        "train",
        "ppo",
        5,
        "max_evaluations",
    )
    assert (run_dir / "model.zip").is_file() and (run_dir / "anytime.csv").is_file()
