"""wormopt.yamlfile reads what yaml.safe_load reads, through libyaml where PyYAML has it."""

import pytest
import yaml
from omegaconf import OmegaConf

from wormopt import yamlfile
from wormopt.config.compose import compose


def test_a_composed_config_and_odd_values_load_as_the_safe_loader_loads_them_through_libyaml():
    assert yaml.__with_libyaml__ and yamlfile._LOADER is yaml.CSafeLoader  # every PyYAML wheel has it
    saved = OmegaConf.to_yaml(compose(["mask=center2", "seed=3"]))  # as Hydra saves a run's config
    odd = "a: [1, 2.5e-3, .inf, null, true, 'x: y']\nb: {c: -0.0, d: 2026-12-25}\nc: ~\n"
    for text in (saved, odd, "- budget=3\n- seed=1\n", ""):
        assert yamlfile.load(text) == yaml.safe_load(text)
    with pytest.raises(yaml.YAMLError):
        yamlfile.load("a: [1, 2")
    with pytest.raises(yaml.YAMLError):  # safe: no Python objects
        yamlfile.load("!!python/object/apply:os.system ['true']")
