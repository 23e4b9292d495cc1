"""The answer key every command compares with: the oracle section of the config, the store behind training,
search, the report and ``wormopt oracle``, unknown optima over the limit, the progress bar and streamed CSV."""

import io
import json
import threading
from math import comb

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf
from settings import SHORT, TINY
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config import enumeration
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError
from wormopt.mcap import read_messages
from wormopt.model.constraint import Constraint
from wormopt.record import settings
from wormopt.report.build import _fill_oracle
from wormopt.runs import oracle_task, train_task
from wormopt.runs.search_task import search_from_cfg
from wormopt.simulator import oracle
from wormopt.simulator.answer import answer_key, progress_bar
from wormopt.simulator.engine import Simulator
from wormopt.simulator.store import OracleStore


def invoke(*args):
    return CliRunner().invoke(app, list(args), prog_name="wormopt")


@pytest.fixture
def enumerations(monkeypatch):
    """Counts the configurations the oracle simulates, whoever asks (training, search, report, command)."""
    counted = []
    real = oracle.enumerate_velocities

    def counting(model, constraint, **kwargs):
        table = real(model, constraint, **kwargs)
        store = kwargs.get("store")
        counted.append(len(table) if store is None else store.simulated)
        return table

    monkeypatch.setattr(oracle, "enumerate_velocities", counting)
    return counted


# -- the oracle section ------------------------------------------------------------------------------------------


def test_oracle_section_defaults_and_store_beside_the_runs(tmp_path):
    cfg = compose([f"runs_root={tmp_path}"])
    conf = enumeration.from_cfg(cfg)
    assert (conf.limit, conf.store, conf.shard, conf.shards) == (2**21, None, None, 1)
    assert enumeration.store_root(cfg) == tmp_path / "oracle-store"
    assert enumeration.store_root(compose([f"oracle.store={tmp_path / 's'}"])) == tmp_path / "s"
    assert not enumeration.is_sharded(conf)
    assert enumeration.is_sharded(enumeration.from_cfg(compose(["oracle.shards=3", "oracle.shard=2"])))


@pytest.mark.parametrize(
    "args, words",
    [
        (["oracle.limit=0"], "oracle.limit=0 is invalid: allowed an integer >= 1"),
        (["oracle.shards=0"], "oracle.shards=0 is invalid: allowed an integer >= 1"),
        (["oracle.shards=3", "oracle.shard=3"], "oracle.shard=3 is invalid: allowed null (all shards) or 0..2"),
        (["oracle.shard=-1"], "oracle.shard=-1 is invalid"),
    ],
)
def test_bad_oracle_settings_are_one_line_naming_key_value_and_allowed(args, words, tmp_path, monkeypatch):
    with pytest.raises(ConfigError) as err:
        enumeration.from_cfg(compose(args))
    assert words in str(err.value) and "\n" not in str(err.value)
    monkeypatch.chdir(tmp_path)
    for command in ("oracle", "search", "train"):
        out = invoke(command, *args, "budget=2", *SHORT)
        assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1, command


def test_limit_and_store_are_how_keys_and_shards_matter_only_to_the_oracle(tmp_path):
    base = compose(["budget=2"])
    how = compose(["budget=2", "oracle.limit=5", f"oracle.store={tmp_path}"])
    sharded = compose(["budget=2", "oracle.shards=3", "oracle.shard=1"])
    for command in ("train", "search", "oracle"):
        assert settings.config_key(how, command) == settings.config_key(base, command)
    for command in ("train", "search"):
        assert settings.config_key(sharded, command) == settings.config_key(base, command)
    assert settings.config_key(sharded, "oracle") != settings.config_key(base, "oracle")
    assert not any(k.startswith("oracle.") for k in settings.setting(sharded, "train"))
    assert {k: v for k, v in settings.setting(sharded, "oracle").items() if k.startswith("oracle.")} == {
        "oracle.shard": 1,
        "oracle.shards": 3,
    }


# -- answer_key ----------------------------------------------------------------------------------------------------


def test_answer_key_reads_the_store_enumerates_within_the_limit_and_is_none_over_it(short_model, tmp_path):
    model = short_model.with_(dynamics={"n_segments": 6})
    store = OracleStore(tmp_path)
    within, over = Constraint(6, budget=2), Constraint(6, budget=3)  # 15 and 20 configurations
    first = answer_key(model, within, store, limit=15)  # the limit is inclusive
    assert len(first) == 15 and store.simulated == 15 and store.path(model, within).is_file()
    again = answer_key(model, within, store, limit=15)
    assert store.simulated == 15 and again.config == first.config
    np.testing.assert_array_equal(again.velocity_mps, first.velocity_mps)
    assert answer_key(model, over, store, limit=15) is None
    assert store.simulated == 15 and not store.path(model, over).exists()
    # a stored table is the answer whatever its size (a merged sharded enumeration): nothing simulated
    assert len(answer_key(model, within, store, limit=1)) == 15 and store.simulated == 15
    # without a store it still enumerates within the limit
    assert answer_key(model, within, None, limit=15).config == first.config


def test_a_job_waits_for_the_one_enumerating_its_entry_and_reads_its_table(short_model, tmp_path):
    """Concurrent jobs of one physics (a sweep's): the second waits on the entry's lock, then reads the first's."""
    model = short_model.with_(dynamics={"n_segments": 5})
    constraint = Constraint(5, budget=2)
    first, second = OracleStore(tmp_path), OracleStore(tmp_path)
    answers = []
    with first.lock(model, constraint):  # the first job is enumerating
        waiting = threading.Thread(target=lambda: answers.append(answer_key(model, constraint, second)))
        waiting.start()
        waiting.join(timeout=1.0)
        assert waiting.is_alive() and answers == []  # blocked on the lock, not simulating
        table = oracle.enumerate_velocities(model, constraint)
        first.save(table, model, constraint)
    waiting.join(timeout=60)
    assert second.simulated == 0 and answers[0].config == table.config
    np.testing.assert_array_equal(answers[0].velocity_mps, table.velocity_mps)


def test_a_second_training_and_a_search_on_the_same_physics_simulate_nothing_for_the_oracle(tmp_path, enumerations):
    args = [*TINY, "budget=2", f"runs_root={tmp_path}"]
    first = train_task.run(compose(args), tmp_path / "a", progress=False).to_json()
    assert enumerations == [comb(11, 2)]  # the first run enumerates the C(11, 2) configurations once
    second = train_task.run(compose([*args, "seed=1"]), tmp_path / "b", progress=False).to_json()
    _, searched = search_from_cfg(compose([*SHORT, "budget=2", f"runs_root={tmp_path}", "method=greedy"]))
    assert enumerations == [comb(11, 2)]  # both read the store
    table = OracleStore(tmp_path / "oracle-store").load(*_problem(args))
    assert table is not None and len(table) == comb(11, 2)
    best = table.optimum()
    for record in (first, second, searched):
        assert (record["oracle_config"], record["oracle_velocity_mps"]) == best
    assert first["velocity_mps"] == table.velocity_mps[table.config.index(first["config"])]


def _problem(args):
    p = Problem.from_cfg(compose(args))
    return p.model, p.constraint


def test_training_over_the_limit_runs_with_the_gap_unknown(tmp_path, monkeypatch, enumerations):
    monkeypatch.chdir(tmp_path)
    # C(20, 10) = 184,756 configurations, over a limit of 100: no oracle, the run still trains and exits 0
    out = invoke("train", *TINY, "dynamics.n_segments=20", "budget=10", "oracle.limit=100", "hydra.run.dir=t")
    assert out.exit_code == 0, out.output
    assert "oracle unknown" in " ".join(out.output.split()) and enumerations == []
    result = json.loads((tmp_path / "t" / "result.json").read_text())
    assert result["status"] == "done" and result["config"].count("X") == 10 and len(result["config"]) == 20
    for key in ("oracle_config", "oracle_velocity_mps", "gap", "gap_mps", "reached_optimum", "timesteps_to_optimum"):
        assert result[key] is None, key
    # the learned configuration's velocity is docs/model.md §4's, simulated alone
    model, constraint = _problem([*SHORT, "dynamics.n_segments=20", "budget=10"])
    active = np.array([c == "X" for c in result["config"]])
    alone = Simulator(model, constraint.mask_vector()).steady_state(active[None])
    assert result["velocity_mps"] == float(alone.velocity[0]) and result["power_w"] == float(alone.power_w[0])
    # each update still logs the policy's configuration and velocity, never a gap
    evals = [m for _, _, m in read_messages(tmp_path / "t" / "training.mcap", "/train/eval")]
    assert [m["timesteps"] for m in evals] == [32, 64, 96]
    assert all("gap" not in m and m["reached_optimum"] is None for m in evals)
    assert evals[-1]["configuration"] == result["config"] and evals[-1]["velocity_mps"] == result["velocity_mps"]
    assert not (tmp_path / "runs" / "oracle-store").exists()  # nothing enumerated, nothing stored


def test_a_multi_budget_run_with_one_budget_over_the_limit_knows_the_others(tmp_path):
    # budgets 1 and 2 of 11: 11 and 55 configurations; with a limit of 20 only budget 1 has an oracle
    args = [*TINY, "env.budgets=[1,2]", "oracle.limit=20", f"runs_root={tmp_path}"]
    result = train_task.run(compose(args), tmp_path / "m", progress=False).to_json()
    one, two = result["per_budget"]
    assert one["oracle_config"].count("X") == 1 and one["reached_optimum"] in (True, False)
    assert two["oracle_config"] is None and two["gap"] is None and two["reached_optimum"] is None
    assert two["config"].count("X") == 2 and result["budgets_at_optimum"] == int(one["reached_optimum"])


# -- wormopt oracle ----------------------------------------------------------------------------------------------


def test_oracle_over_the_limit_is_one_line_with_the_count_and_no_run_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("oracle", "dynamics.n_segments=200")
    assert out.exit_code == 2 and len(out.stderr.strip().splitlines()) == 1
    assert f"allows {2**200:,} configurations" in out.stderr and "limit of 2,097,152" in out.stderr
    assert not (tmp_path / "runs").exists()


def test_a_second_oracle_run_reads_the_store_and_writes_the_same_csv(tmp_path, monkeypatch, enumerations):
    monkeypatch.chdir(tmp_path)
    for name in ("a", "b"):
        out = invoke("oracle", "budget=2", *SHORT, f"hydra.run.dir={name}")
        assert out.exit_code == 0, out.output
    first, second = (json.loads((tmp_path / n / "result.json").read_text()) for n in "ab")
    assert (first["from_store"], second["from_store"]) == (False, True) and enumerations == [comb(11, 2)]
    assert "read from the store" in out.output
    assert (tmp_path / "a" / "oracle.csv").read_bytes() == (tmp_path / "b" / "oracle.csv").read_bytes()
    assert first["oracle_config"] == second["oracle_config"] and second["stored"].endswith("-n11-k2.npz")


def test_csv_is_written_in_blocks_that_join_to_the_whole_table(short_model, tmp_path):
    table = oracle.enumerate_velocities(short_model.with_(dynamics={"n_segments": 5}), Constraint(5))
    blocks = list(table.csv_blocks(rows=7))
    assert len(blocks) == 1 + 5  # the header, then 32 rows in blocks of 7
    assert "".join(blocks) == table.to_csv()
    oracle_task.write_csv(table, tmp_path / "o.csv")
    read = pd.read_csv(tmp_path / "o.csv", dtype={"config": str})
    assert read["config"].tolist() == table.config
    np.testing.assert_allclose(read["velocity_mps"], table.velocity_mps, rtol=1e-8)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_shows_only_for_more_than_one_chunk_and_only_on_a_terminal(monkeypatch):
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    with progress_bar("oracle full") as bar:
        bar(32, 32)  # one chunk: done at once
    assert terminal.getvalue() == ""
    with progress_bar("oracle full") as bar:
        for done in (10, 20, 32):
            bar(done, 32)
    assert "oracle full" in terminal.getvalue() and "32/32" in terminal.getvalue()
    with progress_bar("oracle full", enabled=False) as bar:
        assert bar is None
    monkeypatch.setattr("sys.stderr", io.StringIO())  # not a terminal: quiet
    with progress_bar("oracle full") as bar:
        assert bar is None


# -- the report ----------------------------------------------------------------------------------------------------


def test_report_fills_missing_optima_from_the_runs_store_within_their_limit(tmp_path):
    cfg = compose([*SHORT, f"runs_root={tmp_path}", "oracle.limit=100"])
    physics = {k: OmegaConf.to_container(cfg[k], resolve=True, enum_to_str=True) for k in ("dynamics", "gait", "sim")}
    options = {"runs_root": str(tmp_path), "oracle.limit": 100, "oracle.store": None}
    runs = pd.DataFrame({"physics": [physics], "options": [options]})
    table = pd.DataFrame(
        {"budget": [2, 5], "masked": [(), ()], "oracle_config": [None, None], "oracle_velocity_mps": [np.nan] * 2}
    )
    filled = _fill_oracle(table, runs)
    model, constraint = _problem([*SHORT, "budget=2"])
    stored = OracleStore(tmp_path / "oracle-store").load(model, constraint)  # C(11, 2) = 55 <= 100: enumerated
    assert (
        stored is not None and (filled.at[0, "oracle_config"], filled.at[0, "oracle_velocity_mps"]) == stored.optimum()
    )
    assert pd.isna(filled.at[1, "oracle_velocity_mps"])  # C(11, 5) = 462 > 100: left empty
    assert not OracleStore(tmp_path / "oracle-store").path(model, Constraint(11, 5)).exists()


@pytest.mark.parametrize(
    "method, sections",
    [("greedy", set()), ("anneal", {"anneal"}), ("ea", {"ea"}), ("policy", {"policy", "design"})],
)
def test_a_runs_setting_holds_its_own_methods_section_only_and_another_sections_value_leaves_its_key(method, sections):
    base = compose(["budget=2", f"method={method}"])
    setting = settings.setting(base, "search")
    read = {k.split(".")[1] for k in setting if k.startswith("method.")} - {"name", "max_evaluations"}
    assert read == sections and {"method.name", "method.max_evaluations"} <= set(setting)
    unread = "method.poss.iterations=7" if method != "poss" else "method.ea.steps=7"
    assert settings.config_key(compose(["budget=2", f"method={method}", unread]), "search") == settings.config_key(
        base, "search"
    )
    trained = settings.setting(compose(["budget=2"]), "train")  # method=ppo reads none of the sections
    assert {k for k in trained if k.startswith("method.")} == {"method.name", "method.max_evaluations"}


def test_a_run_saved_with_every_methods_section_is_the_same_configuration_and_group_as_one_saved_without():
    """Runs saved before a setting held only its method's section hold every section at its default: a resume, a
    sweep and the report's grouping take them as the same as a new run's; another value in such a section is not."""
    from wormopt.report.grouping import differing_keys

    now = settings.configuration(compose(["budget=2", "method=anneal"]), "search")
    saved = {**now, "method.ea.steps": 100000, "method.poss.iterations": 100000, "method.design.beam": 8}
    assert settings.changed_keys(saved, now) == [] and differing_keys([saved, now]) == []
    other = {**saved, "method.ea.steps": 7}
    assert settings.changed_keys(other, now) == ["method.ea.steps"] == differing_keys([other, now])
