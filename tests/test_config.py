"""Every config group composes, the YAML matches the schema's defaults, bad values fail in one line."""

import re
from dataclasses import asdict
from enum import Enum

import pytest
from omegaconf import OmegaConf

from wormopt.config.compose import CONF_DIR, compose
from wormopt.config.method import GAConf
from wormopt.config.resolve import Problem
from wormopt.config.schema import EnvConf, PPOConf, RewardConf
from wormopt.errors import ConfigError, PhysicsError
from wormopt.model.params import Dynamics, Gait, SimSettings, WormModel

GROUPS = sorted(p.name for p in CONF_DIR.iterdir() if p.is_dir())


def preset(path):
    """A preset's own values, over those of the presets its ``defaults`` list names (dynamics/passive)."""
    own = OmegaConf.load(path)
    bases = [OmegaConf.load(path.parent / f"{name}.yaml") for name in own.pop("defaults", []) if name != "_self_"]
    return OmegaConf.to_container(OmegaConf.merge(*bases, own))


def assert_holds(composed, want, key):
    """Every value the preset sets is the composed value (an Enum reads as its value or name)."""
    if isinstance(want, dict):
        for k, v in want.items():
            assert_holds(composed[k], v, f"{key}.{k}")
    elif isinstance(want, list):
        assert len(composed) == len(want), key
        for i, (c, w) in enumerate(zip(composed, want)):
            assert_holds(c, w, f"{key}[{i}]")
    elif isinstance(composed, Enum):
        assert want in (composed.value, composed.name), key
    else:
        assert composed == want and isinstance(composed, bool) == isinstance(want, bool), key


@pytest.mark.parametrize("group", GROUPS)
def test_every_option_of_every_group_composes_to_its_values_and_validates(group):
    options = sorted((CONF_DIR / group).glob("*.yaml"))
    assert options
    for option in options:
        cfg = compose([f"{group}={option.stem}"])
        assert_holds(OmegaConf.to_container(cfg[group]), preset(option), f"{group}={option.stem}")
        Problem.from_cfg(cfg)  # raises on a value the model rejects


def test_presets_that_derive_from_others_change_only_what_they_name():
    earthworm, passive = (compose([f"dynamics={name}"]).dynamics for name in ("earthworm", "passive"))
    assert Problem.from_cfg(compose(["dynamics=passive"])).model == WormModel().with_(dynamics={"inactive": "passive"})
    differs = [k for k in earthworm if earthworm[k] != passive[k]]
    assert differs == ["inactive"] and passive.k == 205 and passive.Kp == 2043


def test_yaml_defaults_equal_schema_defaults():
    cfg = compose([])
    assert OmegaConf.to_container(cfg.dynamics) == asdict(Dynamics())
    assert OmegaConf.to_container(cfg.gait) == asdict(Gait())
    assert OmegaConf.to_container(cfg.sim) == asdict(SimSettings())
    assert OmegaConf.to_container(cfg.env) == asdict(EnvConf())
    assert OmegaConf.to_container(cfg.reward) == asdict(RewardConf())
    assert OmegaConf.to_container(cfg.ppo) == asdict(PPOConf())
    assert WormModel.from_cfg(cfg) == WormModel()


def test_mask_presets_hold_the_study_segments():
    assert [list(compose([f"mask={m}"]).mask.segments) for m in ("none", "center2", "center3", "center5")] == [
        [],
        [6, 7],
        [5, 6, 7],
        [4, 5, 6, 7, 8],
    ]
    assert Problem.from_cfg(compose(["mask.segments=[2,9]"])).constraint.label == "mask=2,9"


@pytest.mark.parametrize(
    "override, words",
    [
        (["dynamics.k=abc"], "dynamics.k=abc"),
        (["dynamics.nope=1"], "nope"),
        (["mask=center4"], "unknown mask 'center4': choose one of center2, center3, center5, none"),
        (["budget=two"], "budget=two"),
        (["sim.threads=1.5"], "sim.threads"),
        (["dynamics.inactive=floppy"], "dynamics.inactive='floppy' is unknown: choose one of locked, passive"),
        (["gait.phase=random"], "gait.phase='random' is unknown: choose one of index, rank"),
    ],
)
def test_bad_overrides_are_one_line(override, words):
    with pytest.raises(ConfigError) as err:
        compose(override)
    assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "override, words",
    [
        ("dynamics.m=0", "dynamics.m=0.0 is not physical: allowed finite and > 0"),
        ("dynamics.L0=-1", "dynamics.L0"),
        ("dynamics.mu=-0.1", "dynamics.mu"),
        ("gait.a=1.0", "gait.a=1.0 is not physical: allowed 0 <= a < 1"),
        ("gait.f=0", "gait.f"),
        ("dynamics.n_segments=1", "dynamics.n_segments=1 is not physical: allowed an integer >= 2"),
        ("sim.dt=3e-4", "sim.dt=0.0003 is unstable"),
        ("sim.measure_cycles=0", "sim.measure_cycles"),
    ],
)
def test_non_physical_parameters_name_the_parameter_and_range(override, words):
    with pytest.raises(PhysicsError) as err:
        Problem.from_cfg(compose([override]))
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_choice_outside_its_enum_in_a_hand_built_model_is_not_physical():
    with pytest.raises(PhysicsError, match=r"dynamics.inactive='floppy' is not physical: allowed locked or passive"):
        WormModel(Dynamics(inactive="floppy"))


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["budget=0"], "budget=0 is out of range: allowed 1..11"),
        (["budget=12"], "budget=12 is out of range"),
        (["mask.segments=[0,3]"], "mask.segments has [0]: segments are numbered 1..11"),
        (["mask.segments=[12]"], "mask.segments has [12]"),
        (["mask=center5", "budget=7"], "budget=7 is infeasible with mask.segments=[4, 5, 6, 7, 8]: only 6"),
    ],
)
def test_bad_constraints_are_one_line(overrides, words):
    with pytest.raises(ConfigError) as err:
        Problem.from_cfg(compose(overrides))
    assert words in str(err.value)


def test_critical_dt_is_about_2e_4_with_default_gains():
    from wormopt.model.params import critical_dt

    assert critical_dt(WormModel()) == pytest.approx(2.236e-4, rel=1e-3)
    # the bound is real: just below it the run is fine, just above it the state blows up
    import numpy as np

    from wormopt.simulator.engine import Simulator

    ok = WormModel().with_(sim={"dt": 2.2e-4, "warmup_cycles": 1, "measure_cycles": 1})
    assert np.isfinite(Simulator(ok).steady_state(np.ones((1, 11), bool)).velocity).all()
    ok.sim.dt = 2.3e-4  # bypass validation to show what it prevents
    with pytest.raises(PhysicsError, match="collapsed|diverged"):
        Simulator(ok).steady_state(np.ones((1, 11), bool))


def _choices(cls: type) -> list[type]:
    return [c for sub in cls.__subclasses__() for c in (sub, *_choices(sub))]


def test_every_choice_reads_and_writes_as_its_value():
    import json

    from wormopt.config import calibrate, codesign, method, schema  # noqa: F401  # every Choice defined
    from wormopt.model.choice import Choice

    found = _choices(Choice)
    assert {"EnvKind", "ObjectiveName", "PolicyKind", "MethodName", "CalibrateMethod", "CodesignMethod"} <= {
        c.__name__ for c in found
    }
    for choice in found:
        for member in choice:
            assert member.name == member.value  # OmegaConf reads and writes the names
            assert (str(member), f"{member}", f"{member:>0}", json.dumps(member)) == (
                member.value,
                member.value,
                member.value,
                json.dumps(member.value),
            )
    cfg = compose(["gait.phase=rank", "method=ea", "method.ea.variant=fast"])
    assert OmegaConf.to_yaml(cfg.gait).splitlines()[-1] == "phase: rank"
    assert (cfg.gait.phase, cfg.method.name, cfg.method.ea.variant) == ("rank", "ea", "fast")


def test_method_and_oracle_sections_are_their_dataclasses_from_a_config_a_dict_or_nothing():
    from wormopt.config import enumeration, method
    from wormopt.config.enumeration import OracleConf
    from wormopt.config.method import EAConf, MethodConf, MethodName

    ea = method.from_cfg(compose(["method=ea", "method.ea.variant=fast"]))
    assert isinstance(ea, MethodConf) and isinstance(ea.ea, EAConf)
    assert (ea.name, ea.ea.variant, ea.max_evaluations) == (MethodName.ea, "fast", 100)
    assert method.from_cfg({"name": "ga", "ga": {"pop_size": 7}}) == MethodConf(name="ga", ga=GAConf(pop_size=7))
    assert enumeration.from_cfg({}) == OracleConf()
    assert enumeration.from_cfg({"oracle": {"limit": 5}}) == OracleConf(limit=5)
    for bad, words in (
        ({"name": "ga", "ga": {"pop_sise": 7}}, "Key 'pop_sise' not in 'GAConf' (full_key: method.ga.pop_sise)"),
        ({"name": "hill"}, "method.name='hill' is unknown: choose one of ppo, random"),
    ):
        with pytest.raises(ConfigError, match=re.escape(words)):
            method.from_cfg(bad)
    with pytest.raises(ConfigError, match=re.escape("could not be converted to Integer (full_key: oracle.limit)")):
        enumeration.from_cfg({"oracle": {"limit": "many"}})


def test_compose_hands_out_copies_that_resolve_their_own_run_directory_and_reads_an_edited_preset(
    tmp_path, monkeypatch
):
    """compose keeps what it composed (a second composition is a copy): each copy is the caller's own, draws its own
    run directory suffix, and a preset in ./conf edited or added since composes afresh."""
    first, second = compose(["budget=3"], with_hydra=True), compose(["budget=3"], with_hydra=True)
    assert first is not second and first.budget == second.budget == 3
    first.seed = 7
    assert second.seed == 0 and compose(["budget=3"]).seed == 0
    assert first.hydra.run.dir != second.hydra.run.dir  # the random suffix, resolved per copy
    monkeypatch.chdir(tmp_path)
    (tmp_path / "conf" / "target").mkdir(parents=True)
    preset = tmp_path / "conf" / "target" / "mine.yaml"
    preset.write_text("name: mine\nrows:\n  - {budget: 2, velocity_mps: 0.02}\n")
    assert compose(["target=mine"]).target.rows[0].velocity_mps == 0.02
    preset.write_text("name: mine\nrows:\n  - {budget: 2, velocity_mps: 0.025}\n")
    assert compose(["target=mine"]).target.rows[0].velocity_mps == 0.025
