"""Calibration: the fitted preset reproduces its residual table exactly, resume equals an uninterrupted
run, the masked_as shortcut is exact where it is used, bad input is one line."""

import csv
import json
import shutil
import stat

import numpy as np
import pytest
from omegaconf import OmegaConf

from wormopt.calibrate import calibrate, check, evaluate_target, residuals
from wormopt.calibrate.fit import fingerprint
from wormopt.calibrate.parameters import OPTIONS
from wormopt.calibrate.targets import load_targets
from wormopt.config.calibrate import CalibrateConf, Calibration
from wormopt.config.compose import compose
from wormopt.config.resolve import Problem
from wormopt.errors import ConfigError, WormoptError
from wormopt.model import configuration
from wormopt.model.constraint import Constraint
from wormopt.record.settings import flatten
from wormopt.simulator import oracle
from wormopt.simulator.engine import Simulator

TINY_TARGET = """name: tiny
rows:
  - {budget: 2, velocity_mps: 0.01, side: posterior, pattern: "posterior pair"}
  - {mask: [3], velocity_mps: 0.02, weight: 2.0}
  - {config: ".XX.X", velocity_mps: 0.015}
  - {mask: [], velocity_mps: 0.03}
"""
# the ./conf search path is absent in most working directories; Hydra's warning about it is expected
pytestmark = pytest.mark.filterwarnings("ignore:provider=hydra.searchpath in main, path=conf is not available")
SHORT = ["sim.warmup_cycles=1", "sim.measure_cycles=1", "dynamics.n_segments=5", "target=tiny"]


def resolved(overrides: list[str]) -> Calibration:
    """The calibration of a composed config, as the task resolves it."""
    return Calibration.from_cfg(compose(overrides))


@pytest.fixture()
def tiny(tmp_path, monkeypatch):
    """A user's own target in ./conf/target/tiny.yaml of the working directory (5 segments)."""
    (tmp_path / "conf" / "target").mkdir(parents=True)
    (tmp_path / "conf" / "target" / "tiny.yaml").write_text(TINY_TARGET)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_study_target_loads_its_ten_rows_and_calibrate_yaml_equals_schema():
    cfg = compose([])
    assert OmegaConf.to_container(cfg.calibrate) == OmegaConf.to_container(OmegaConf.structured(CalibrateConf()))
    name, targets = load_targets(Calibration.from_cfg(cfg).target, 11)
    assert name == "study" and [len(t.configs) for t in targets] == [11, 165, 462, 330, 11, 1, 2048, 512, 256, 64]


def test_option_table_names_the_model_options_with_the_default_first():
    assert OPTIONS["dynamics.inactive"] == ("locked", "passive")
    assert OPTIONS["dynamics.masked_as"] == ("inactive", "passive")
    assert OPTIONS["dynamics.friction_segment"] == ("own", "prev", "mean")
    assert OPTIONS["gait.phase"] == ("index", "rank")


def test_fitted_preset_reproduces_the_residual_table_exactly(tiny):
    overrides = [*SHORT, "calibrate.params=[gait.f,gait.a]", "calibrate.max_evals=6"]
    result = calibrate(resolved(overrides), tiny / "run", progress=False)
    assert set(result["point"]) == {"gait.f", "gait.a"} and result["n_evaluations"] == 7
    assert result["loss"] <= result["start_loss"]
    # the preset, copied into ./conf/fitted/, composes to the same floats as the overrides
    (tiny / "conf" / "fitted").mkdir()
    shutil.copy(tiny / "run" / "fitted.yaml", tiny / "conf" / "fitted" / "fit.yaml")
    by_preset = compose([*SHORT, "+fitted=fit"])
    by_overrides = compose([*SHORT, *result["overrides"]])
    assert by_preset.gait.f == by_overrides.gait.f == result["fitted"]["gait"]["f"]
    assert by_preset.gait.a == by_overrides.gait.a == result["fitted"]["gait"]["a"]
    model = Problem.from_cfg(by_preset).model
    with open(tiny / "run" / "residuals.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["constraint"] for r in table] == ["budget=2", "mask=3", "config=.XX.X", "full"]
    constraints = [Constraint(5, budget=2), Constraint(5, masked=frozenset({3})), None, Constraint(5)]
    for row, written, constraint in zip(result["rows"], table, constraints):
        if constraint is None:  # one explicit configuration
            config, v = ".XX.X", float(Simulator(model).steady_state(configuration.parse(".XX.X", 5)).velocity[0])
        else:
            config, v = oracle.enumerate_velocities(model, constraint).optimum()
        assert row["model_config"] == written["model_config"] == config
        assert row["model_velocity_mps"] == float(written["model_velocity_mps"]) == v  # exactly
        assert float(written["rel_error"]) == (v - row["target_velocity_mps"]) / row["target_velocity_mps"]
    weights = [1.0, 2.0, 1.0, 1.0]
    assert result["loss"] == pytest.approx(sum(w * r["rel_error"] ** 2 for w, r in zip(weights, result["rows"])))
    bias = configuration.pattern(configuration.parse(result["rows"][0]["model_config"], 5)).posterior_bias
    assert table[0]["pattern_match"] == str(bias > 0).lower() and table[1]["pattern_match"] == ""
    for name in ("fitted.yaml", "residuals.csv", "residuals.md", "residuals.png"):
        assert stat.S_IMODE((tiny / "run" / name).stat().st_mode) == 0o644
    assert (tiny / "run" / "residuals.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tiny / "run" / "residuals.md").read_text().splitlines()
    assert len(md) == 4 + 4 and md[4].startswith("| budget=2 | 0.0100 |")


def test_masked_as_inactive_shares_one_batch_exactly_and_passive_does_not(tiny):
    cfg = compose(SHORT)
    _, targets = load_targets(Calibration.from_cfg(cfg).target, 5)
    shared, apart = residuals.make_layout(targets, False), residuals.make_layout(targets, True)
    assert shared.n_configs == 32 and len(shared.batches) == 1  # the mask=[] row needs all 2^5
    assert apart.n_configs == 32 + 16 and len(apart.batches) == 2  # mask=[3] simulated on its own
    masked_configs = Constraint(5, masked=frozenset({3})).configurations()
    model = Problem.from_cfg(cfg).model
    mask = np.array([False, False, True, False, False])
    plain = Simulator(model).steady_state(masked_configs).velocity
    assert np.array_equal(Simulator(model, mask).steady_state(masked_configs).velocity, plain)
    passive = model.with_(dynamics={"masked_as": "passive"})
    assert not np.allclose(Simulator(passive, mask).steady_state(masked_configs).velocity, plain, atol=1e-6)


@pytest.mark.parametrize("method", ["scipy", "optuna"])
def test_interrupted_calibration_resumes_to_the_uninterrupted_answer(tiny, monkeypatch, method):
    overrides = [
        *SHORT,
        f"calibrate.method={method}",
        "calibrate.params=[gait.f]",
        "calibrate.options=[dynamics.inactive]",
        "calibrate.max_evals=4",
        "seed=3",
    ]
    whole = calibrate(resolved(overrides), tiny / "whole", progress=False)
    real, calls = residuals.evaluate, []

    def cut(*args, **kwargs):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(residuals, "evaluate", cut)
    with pytest.raises(KeyboardInterrupt):
        calibrate(resolved(overrides), tiny / "cut", progress=False)
    monkeypatch.setattr(residuals, "evaluate", real)
    resumed = calibrate(resolved(overrides), tiny / "cut", progress=False)
    assert resumed["n_simulated"] == whole["n_simulated"] - 3  # three points came from the log
    for key in ("point", "loss", "rows", "start_loss", "n_evaluations", "configs_per_evaluation"):
        assert resumed[key] == whole[key]
    for name in ("fitted.yaml", "residuals.csv", "residuals.md"):
        assert (tiny / "cut" / name).read_text() == (tiny / "whole" / name).read_text()
    assert {"locked", "passive"} >= {resumed["point"]["dynamics.inactive"]}


def test_a_run_directory_of_other_settings_is_refused_and_more_evaluations_continue_it(tiny):
    base = [*SHORT, "calibrate.params=[gait.f,gait.a]"]
    calibrate(resolved([*base, "calibrate.max_evals=2"]), tiny / "r", progress=False)
    with pytest.raises(ConfigError, match=r"other settings \(calibrate.xtol\)"):
        calibrate(resolved([*base, "calibrate.max_evals=2", "calibrate.xtol=0.01"]), tiny / "r", progress=False)
    longer = calibrate(resolved([*base, "calibrate.max_evals=5"]), tiny / "r", progress=False)
    fresh = calibrate(resolved([*base, "calibrate.max_evals=5"]), tiny / "fresh", progress=False)
    assert longer["n_simulated"] == fresh["n_simulated"] - 2  # the first run simulated the start and one vertex
    assert (longer["point"], longer["loss"], longer["rows"]) == (fresh["point"], fresh["loss"], fresh["rows"])


@pytest.mark.parametrize(
    "override, message",
    [
        (["target=no_such_robot"], "unknown target 'no_such_robot'"),
        (["calibrate.params=[gait.zz]"], "calibrate.params has unknown key 'gait.zz'"),
        (["calibrate.params=[dynamics.inactive]"], "it is categorical"),
        (["calibrate.options=[dynamics.colour]"], "calibrate.options has unknown key 'dynamics.colour'"),
        (["calibrate.bounds.gait.f=[-1,2]"], r"calibrate.bounds.gait.f=\[-1, 2\] is not physical"),
        (["calibrate.bounds.gait.a=[0.1,1.5]"], r"calibrate.bounds.gait.a=\[0.1, 1.5\] is not physical"),
        (["calibrate.params=[dynamics.k]", "+calibrate.bounds.dynamics.k=[300,200]"], "is not physical"),
        (["calibrate.method=grid"], "calibrate.method='grid' is unknown"),
    ],
)
def test_bad_input_is_one_line_config_error(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message) as err:
        calibrate(resolved(["sim.warmup_cycles=1", "sim.measure_cycles=1", *override]), tmp_path, progress=False)
    assert "\n" not in str(err.value) and isinstance(err.value, WormoptError)
    assert not (tmp_path / "calibration_log.jsonl").exists()


def test_evaluate_target_gives_the_starting_rows_and_a_configuration_pattern_must_match_exactly(tiny):
    (tiny / "conf" / "target" / "exact.yaml").write_text(
        "name: exact\nrows:\n  - {budget: 3, velocity_mps: 0.02, pattern: '..XXX'}\n"
        "  - {budget: 2, velocity_mps: 0.01, pattern: 'XX...'}\n"
    )
    overrides = [*SHORT[:3], "target=exact", "calibrate.params=[gait.f]", "calibrate.max_evals=1"]
    rows = evaluate_target(resolved(overrides))
    model = Problem.from_cfg(compose(overrides)).model
    best3, v3 = oracle.enumerate_velocities(model, Constraint(5, budget=3)).optimum()
    best2, _ = oracle.enumerate_velocities(model, Constraint(5, budget=2)).optimum()
    assert [r["model_config"] for r in rows] == [best3, best2] and rows[0]["model_velocity_mps"] == v3
    assert [r["pattern_match"] for r in rows] == [best3 == "..XXX", best2 == "XX..."]
    assert best2 != "XX..."  # two head segments alone do not make the fastest pair, so one row fails
    result = calibrate(resolved(overrides), tiny / "exact", progress=False)
    assert result["start_rows"] == rows and result["n_evaluations"] == 2


def test_check_refuses_bad_input_before_any_simulation(tiny):
    check(resolved(SHORT))  # a good config passes
    with pytest.raises(ConfigError, match=r"target.rows\[0\].velocity_mps=0.0"):
        check(resolved([*SHORT, "target.rows.0.velocity_mps=0"]))
    with pytest.raises(ConfigError, match=r"target.rows\[0\].side='front'"):
        check(resolved([*SHORT, "target.rows.0.side=front"]))


def test_options_alone_are_enumerated_and_the_best_combination_is_kept(tiny):
    overrides = [*SHORT, "calibrate.params=[]", "calibrate.options=[dynamics.inactive,dynamics.masked_as]"]
    result = calibrate(resolved(overrides), tiny / "opts", progress=False)
    assert result["n_evaluations"] == 1 + 4 and result["n_simulated"] == 4  # the start is locked/inactive
    losses = {}
    for inactive in ("locked", "passive"):
        for masked_as in ("inactive", "passive"):
            rows = evaluate_target(
                resolved([*SHORT, f"dynamics.inactive={inactive}", f"dynamics.masked_as={masked_as}"])
            )
            losses[(inactive, masked_as)] = sum(r["weight"] * r["rel_error"] ** 2 for r in rows)
    best = min(losses, key=losses.get)
    assert (result["point"]["dynamics.inactive"], result["point"]["dynamics.masked_as"]) == best
    assert result["loss"] == pytest.approx(losses[best], rel=1e-12)
    assert result["fitted"] == {"dynamics": {"inactive": best[0], "masked_as": best[1]}}
    assert result["configs_per_evaluation"] == [32, 48]  # masked_as=passive simulates mask=[3] apart


def test_search_box_comes_from_calibrate_bounds_or_a_factor_four_around_a_dynamics_default():
    from wormopt.calibrate.parameters import build_space, start_point

    calibration = resolved(["calibrate.params=[gait.f,dynamics.k,gait.dphi]", "calibrate.bounds.gait.f=[0.5,3]"])
    space = build_space(calibration.settings, calibration.base)
    assert space.bounds == ((0.5, 3.0), (205.0 / 4, 205.0 * 4), (0.05, 3.14))
    assert start_point(calibration.base, space) == [1.335, 205.0, 2 * np.pi / 11]  # dphi null is one wave per body
    assert space.from_unit([0.0, 1.0, 2.0]) == [0.5, 820.0, 3.14]  # clipped into the box


def test_the_fingerprint_is_the_one_earlier_logs_were_written_with(tiny):
    """A log written when calibration read the composed config still resumes: its sections' keys and values (less
    sim.threads and calibrate.max_evals) and the seed, as JSON reads them back."""
    bounds = ["calibrate.params=[dynamics.k]", "+calibrate.bounds.dynamics.k=[100,400]"]
    cfg = compose([*SHORT, *bounds, "seed=3", "gait.dphi=1", "dynamics.inactive=passive", "sim.threads=2"])
    tree = {k: OmegaConf.to_container(cfg[k], resolve=True) for k in ("dynamics", "gait", "sim", "target", "calibrate")}
    del tree["sim"]["threads"], tree["calibrate"]["max_evals"]
    assert json.loads(json.dumps(flatten({**tree, "seed": 3}))) == fingerprint(Calibration.from_cfg(cfg))


def test_calibrate_command_writes_its_record_and_resume_continues_it(tiny):
    import json

    from typer.testing import CliRunner

    from wormopt.cli.main import app

    runner = CliRunner()
    run_dir = tiny / "runs" / "cal"
    args = ["calibrate", *SHORT, "calibrate.params=[gait.f]", "calibrate.max_evals=3", f"hydra.run.dir={run_dir}"]
    out = runner.invoke(app, args, prog_name="wormopt")
    assert out.exit_code == 0, out.output
    record = json.loads((run_dir / "result.json").read_text())
    assert (record["command"], record["status"], record["target"]) == ("calibrate", "done", "tiny")
    assert record["n_evaluations"] == 4 and record["loss"] <= record["start_loss"]  # the start, then 3 asked for
    assert [r["constraint"] for r in record["rows"]] == [r["constraint"] for r in record["start_rows"]]
    assert "fitted: gait.f=" in out.output
    more = runner.invoke(app, ["calibrate", f"resume={run_dir}", "calibrate.max_evals=6"], prog_name="wormopt")
    assert more.exit_code == 0, more.output
    longer = json.loads((run_dir / "result.json").read_text())
    assert longer["n_evaluations"] == 7 and longer["loss"] <= record["loss"]
    bad = runner.invoke(app, ["calibrate", f"resume={tiny}"], prog_name="wormopt")
    assert bad.exit_code == 2 and "not a wormopt run directory" in bad.stderr
