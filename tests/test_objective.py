"""The objective: closed forms, one-line bad input, and PPO's envs, the search and the oracle agreeing on it."""

import json
import math

import numpy as np
import pytest
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.env.paper import EarthwormEnv
from wormopt.env.placement import PlacementEnv
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.model.objective import COT_CAP, OBJECTIVES, Failures, Objective, cost_of_transport
from wormopt.model.params import WormModel
from wormopt.runs.search_task import search_from_cfg
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator

SIM = {"warmup_cycles": 1, "measure_cycles": 1}
SMALL = ["dynamics.n_segments=6", "budget=2", *SHORT]  # C(6, 2) = 15 configurations of two gait cycles

# three configurations: advancing, standing still without work, moving backwards
V = np.array([0.05, 0.0, -0.01])  # [m/s]
P = np.array([0.4, 0.0, 0.2])  # P+ [W]
N_ACTIVE = np.array([5, 0, 2])
MASS, G = 12 * 0.07, 9.8  # 11 segments: 12 masses of 0.07 kg


@pytest.fixture(autouse=True)
def in_tmp(tmp_path, monkeypatch):
    """Runs, and the oracle store under runs/, go to the test's own directory."""
    monkeypatch.chdir(tmp_path)


def short(n: int) -> WormModel:
    """n segments, two gait cycles per configuration."""
    return WormModel().with_(dynamics={"n_segments": n}, sim=SIM)


def test_each_objective_scores_its_closed_form():
    cot = cost_of_transport(P, V, MASS, G)
    assert cot[0] == pytest.approx(0.4 / (MASS * G * 0.05)) and np.isnan(cot[1:]).all()
    closed = {
        "study": [10 * 0.05 + 0.33 * 5, 0.0, 10 * -0.01 + 0.33 * 2],
        "speed": [0.05, 0.0, -0.01],
        "cost_of_transport": [-0.4 / (MASS * G * 0.05), -COT_CAP, -COT_CAP],  # not advancing: the worst
        "speed_per_watt": [0.05 / 0.4, 0.0, -0.01 / 0.2],  # no power, no motion: 0
        "speed_minus_power": [0.05 - 0.2 * 0.4, 0.0, -0.01 - 0.2 * 0.2],
        "fault_tolerant": [0.02, 0.0, -0.03],  # the worst failure's velocity (tests/test_faults.py)
    }
    assert sorted(closed) == sorted(OBJECTIVES)
    failed = Failures(np.array([0.02, 0.0, -0.03]), np.array([0.03, 0.0, -0.02]))
    for name, expected in closed.items():
        score = Objective(name=name, weight=0.2).score(V, P, N_ACTIVE, cot, failed)
        assert score.tolist() == pytest.approx(expected, rel=1e-12), name
    # a worm creeping at 1e-6 m/s has a COT of order 5e5: capped, never better than standing still
    creeping = Objective(name="cost_of_transport").score(np.array([1e-6]), np.array([0.4]), np.array([5]), None)
    assert creeping.tolist() == [-COT_CAP]


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"name": "fastest"}, "reward.objective='fastest' is unknown: choose one of study, speed,"),
        ({"name": "speed_minus_power", "weight": -0.1}, "reward.weight=-0.1 must be a finite number >= 0"),
        ({"weight": math.inf}, "reward.weight=inf must be a finite number >= 0"),
        ({"alpha": math.nan}, "reward.alpha=nan must be a finite number"),
    ],
)
def test_a_bad_objective_is_a_one_line_config_error(kwargs, words):
    with pytest.raises(ConfigError) as err:
        Objective(**kwargs)
    assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "command, override, words",
    [
        ("oracle", "reward.objective=fastest", "reward.objective='fastest' is unknown"),
        ("oracle", "reward.weight=-1", "reward.weight=-1.0 must be a finite number >= 0"),
        ("search", "reward.objective=fastest", "reward.objective='fastest' is unknown"),
        ("train", "reward.weight=nan", "reward.weight=nan must be a finite number >= 0"),
    ],
)
def test_bad_objective_on_the_command_line_is_one_line_exit_2_and_no_run_dir(
    tmp_path, monkeypatch, command, override, words
):
    monkeypatch.chdir(tmp_path)  # runs_root=runs: no index may be written either
    run_dir = tmp_path / "run"
    method = ["method=random", "method.max_evaluations=3"] if command == "search" else []
    result = CliRunner().invoke(app, [command, *SMALL, *method, override, f"hydra.run.dir={run_dir}"])
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and words in lines[0], result.output
    assert "Traceback" not in result.output and not run_dir.exists() and not (tmp_path / "runs").exists()


def test_presets_compose_to_their_objectives():
    energy = compose(["reward=energy"]).reward
    assert (energy.objective, energy.weight) == ("speed_minus_power", 0.22)
    assert Objective.from_conf(compose(["reward=cost_of_transport"]).reward).name == "cost_of_transport"
    study = Objective.from_conf(compose([]).reward)
    assert (study.name, study.alpha, study.beta) == ("study", 10.0, 0.33)


def test_study_leaves_the_pinned_rewards_bitwise_unchanged():
    # the numbers the envs gave before objectives existed (N = 6, two gait cycles), as float32 hex
    place = PlacementEnv(budget=2, n_segments=6, sim=SIM)
    place.reset(seed=0)
    place.step(1)
    _, reward, terminated, _, _ = place.step(3)
    assert terminated and float(reward).hex() == "0x1.5b54ec0000000p-1"
    paper = EarthwormEnv(n_segments=6, sim=SIM, horizon=3)
    paper.reset(seed=0)
    rewards = [float(paper.step(np.array([1, 0, 1, 1, 0, 1]))[1]).hex() for _ in range(3)]
    assert rewards == ["0x1.8163180000000p+0", "0x1.89936c0000000p+0", "0x1.89937e0000000p+0"]


def test_placement_under_speed_minus_power_rewards_v_minus_lambda_p_of_the_oracle():
    lam = 0.22
    table = oracle.enumerate_velocities(short(6), Constraint(6, 2))
    env = PlacementEnv(budget=2, n_segments=6, sim=SIM, objective="speed_minus_power", weight=lam)
    for first, second in ((0, 1), (1, 3), (2, 5)):
        env.reset(seed=0)
        env.step(first)
        _, reward, terminated, _, info = env.step(second)
        energy = table.energy(info["configuration"])
        velocity = table.velocities()[info["configuration"]]
        assert terminated and info["velocity"] == velocity
        assert reward == np.float32(velocity - lam * energy["power_w"])
    assert env.core.cache.simulated == 3  # one simulation per configuration gives velocity and power


def test_paper_env_energy_reward_reads_the_periods_power():
    lam = 0.22
    active = np.array([1, 1, 1, 0, 1, 1])
    env = EarthwormEnv(n_segments=6, sim=SIM, horizon=2, objective="speed_minus_power", weight=lam)
    env.reset(seed=0)
    steps = [env.step(active) for _ in range(2)]
    # the second period is the steady state's measured cycle: its P+ is the steady state's (the periods' step
    # counts differ from the window's by a step of rounding)
    _, reward, _, truncated, info = steps[1]
    steady = Simulator(env.core.model).steady_state(active[None].astype(bool))
    power = (info["velocity"] - float(reward)) / lam
    assert truncated and power == pytest.approx(float(steady.power_w[0]), rel=2e-3)
    assert info["velocity"] == pytest.approx(float(steady.velocity[0]), rel=2e-3)
    # under cost_of_transport every period's reward is finite, the worst for a period that does not advance
    env = EarthwormEnv(n_segments=6, sim=SIM, horizon=3, objective="cost_of_transport")
    env.reset(seed=0)
    for action in (np.zeros(6, int), active, active):
        _, reward, _, _, info = env.step(action)
        assert np.isfinite(reward) and -COT_CAP <= reward < 0
        assert (reward == -COT_CAP) == (info["velocity"] <= 0)


def test_search_under_cost_of_transport_finds_the_oracles_cheapest_configuration():
    cfg = compose([*SMALL, "reward=cost_of_transport", "method=anneal", "method.max_evaluations=15", "seed=1"])
    result, fields = search_from_cfg(cfg)
    table = oracle.enumerate_velocities(short(6), Constraint(6, 2))
    cheapest = int(np.nanargmin(table.cost_of_transport))
    assert fields["objective"] == "cost_of_transport" and fields["oracle_config"] == table.config[cheapest]
    assert fields["oracle_score"] == -table.cost_of_transport[cheapest]
    assert fields["config"] == table.config[cheapest] and fields["score"] == fields["oracle_score"]
    assert (fields["gap"], fields["gap_score"], fields["reached_optimum"]) == (0.0, 0.0, True)
    assert table.best(Objective(name="cost_of_transport"))[0] == table.config[cheapest]
    assert result.rows[-1].best_score == fields["score"]


@pytest.mark.parametrize("choice", ["reward=cost_of_transport", "objective=cost_of_transport"])
def test_oracle_command_ranks_each_budget_by_the_objective_as_preset_or_short_form(tmp_path, choice):
    run_dir = tmp_path / "o"
    args = ["oracle", "dynamics.n_segments=5", *SHORT, choice, f"hydra.run.dir={run_dir}"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "best by cost_of_transport:" in result.stdout
    saved = json.loads((run_dir / "result.json").read_text())
    table = oracle.enumerate_velocities(short(5), Constraint(5))
    cot = np.where(np.isnan(table.cost_of_transport), np.inf, table.cost_of_transport)
    for row in saved["best_per_budget"]:
        k = row["n_active"]
        idx = np.flatnonzero(table.n_active == k)
        if np.isfinite(cot[idx]).any():  # budgets with an advancing configuration: the cheapest per metre
            assert row["config"] == table.config[int(idx[np.argmin(cot[idx])])], k
            assert row["score"] == -row["cost_of_transport"]
    assert saved["objective"] == "cost_of_transport"
    assert saved["objective_config"] == table.config[int(np.argmin(cot))]
    assert saved["oracle_config"] == table.optimum()[0]  # oracle_* stays the fastest


def test_the_cache_gives_the_steady_state_of_one_simulation():
    env = PlacementEnv(budget=2, n_segments=6, sim=SIM)
    cache = env.core.cache
    rows = np.array([configuration.parse(c, 6) for c in ("XX....", "..X.X.", "XX....")])
    steady = cache.states(rows)
    fresh = Simulator(env.core.model).steady_state(rows[:2])
    assert cache.simulated == 2 and steady.velocity.tolist() == [*fresh.velocity.tolist(), fresh.velocity[0]]
    assert steady.power_w.tolist() == [*fresh.power_w.tolist(), fresh.power_w[0]]
    assert cache.velocities(rows).tolist() == steady.velocity.tolist() and cache.simulated == 2


def test_training_under_energy_records_the_score_gap_against_the_oracles_best_score(tmp_path):
    from settings import train_tiny

    result = train_tiny(tmp_path, "energy", "dynamics.n_segments=6", "budget=2", "reward=energy")
    table = oracle.enumerate_velocities(short(6), Constraint(6, 2))
    objective = Objective(name="speed_minus_power", weight=0.22)
    best_config, best_velocity, best_score = table.best(objective)
    i = table.config.index(result["config"])
    score = float(table.velocity_mps[i] - 0.22 * table.power_w[i])
    assert result["objective"] == "speed_minus_power" and result["score"] == pytest.approx(score, rel=1e-12)
    assert (result["oracle_config"], result["oracle_score"]) == (best_config, best_score)
    assert result["oracle_velocity_mps"] == best_velocity
    assert result["gap_score"] == pytest.approx(best_score - score) and result["gap"] == pytest.approx(
        (best_score - score) / abs(best_score)
    )
    assert result["gap_mps"] == pytest.approx(best_velocity - table.velocity_mps[i])


def test_training_under_energy_stays_under_its_cap_of_evaluations(tmp_path):
    from settings import TINY
    from stable_baselines3.common.callbacks import BaseCallback

    from wormopt.runs import train_task

    class KeepEnv(BaseCallback):
        def _on_training_start(self):
            self.env = self.training_env

        def _on_step(self):
            return True

    keep = KeepEnv()
    cfg = compose([*TINY, "budget=2", "reward=energy", "method.max_evaluations=7"])
    result = train_task.run(cfg, tmp_path / "cap", callbacks=[keep], progress=False).to_json()
    # the energy rewards read the cache's steady states through its capped velocities: exactly the cap
    assert keep.env.core.cache.simulated == 7 and (result["evaluations"], result["stop"]) == (7, "max_evaluations")
