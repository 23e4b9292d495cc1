"""The per-segment placement policy: its features, weights that fit any N, warm starts, bad input."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from settings import SHORT, TINY, train_tiny
from stable_baselines3.common.save_util import load_from_zip_file
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.config.resolve import EnvSpec, Problem
from wormopt.config.schema import PolicyKind, PPOConf
from wormopt.design import pretrain
from wormopt.design.policy import FamilyFeatures
from wormopt.env.factory import make_vec_env
from wormopt.env.family import N_FEATURES
from wormopt.runs.parts import ppo_settings
from wormopt.training import checkpoint
from wormopt.training.segments import SegmentFeatures, SegmentPolicy, segment_inputs
from wormopt.training.train import build_algorithm, policy_setup


def _policy(n: int) -> SegmentPolicy:
    obs = gym.spaces.Box(0.0, 1.0, (2 * n + 1,), np.float32)
    return SegmentPolicy(obs, gym.spaces.Discrete(n), lambda _: 1e-3, features_extractor_kwargs={"channels": 8})


def test_segment_inputs_of_a_hand_made_observation():
    # N = 5: segments 1 and 3 (0-based) picked, segment 4 masked, 2 picks left
    obs = th.tensor([[0, 1, 0, 1, 0, 0, 0, 0, 0, 1, 2 / 5]], dtype=th.float32)
    x = segment_inputs(obs)[0]
    assert x.shape == (6, 5)
    np.testing.assert_allclose(x[0], [0, 1, 0, 1, 0])  # picked
    np.testing.assert_allclose(x[1], [0, 0, 0, 0, 1])  # masked
    np.testing.assert_allclose(x[2], [0, 0, 0, 0, 1])  # after the last pick (segment 3)
    np.testing.assert_allclose(x[3], [0, 0.25, 0.5, 0.75, 1])  # position
    np.testing.assert_allclose(x[4], [0.2] * 5, rtol=1e-6)  # 2 picks left / 10
    # free segments after the last pick: only segment 4, and it is masked -> clamped to 1: 2 / 1
    np.testing.assert_allclose(x[5], [2.0] * 5, rtol=1e-6)


def test_weights_fit_every_number_of_segments_and_score_each_segment():
    small, large = _policy(11), _policy(20)
    shapes = {k: tuple(v.shape) for k, v in small.state_dict().items()}
    assert shapes == {k: tuple(v.shape) for k, v in large.state_dict().items()}
    large.load_state_dict(small.state_dict())
    obs = th.zeros((3, 41))
    obs[:, 40] = 10 / 20
    masks = np.ones((3, 20), dtype=bool)
    masks[:, 15:] = False
    dist = large.get_distribution(obs, action_masks=masks)
    probs = dist.distribution.probs
    assert probs.shape == (3, 20)
    np.testing.assert_allclose(probs.sum(dim=1).detach().numpy(), 1.0, rtol=1e-6)
    assert th.all(probs[:, 15:] == 0)  # masked segments get no probability
    assert large.predict_values(obs).shape == (3, 1)


@pytest.mark.parametrize("kernel, depth", [(3, 1), (9, 3)])
def test_segment_kernel_and_depth_set_the_convolutions_of_the_segments_and_the_family_policy(kernel, depth):
    conf = PPOConf(policy=PolicyKind.segments, segment_channels=4, segment_kernel=kernel, segment_depth=depth)
    for setup, extractor_class, width in (
        (policy_setup, SegmentFeatures, 2 * 11 + 1),
        (pretrain.policy_setup, FamilyFeatures, N_FEATURES * 11),
    ):
        _, kwargs = setup(conf)
        space = gym.spaces.Box(0.0, 1.0, (width,), np.float32)
        extractor = extractor_class(space, **kwargs["features_extractor_kwargs"])
        convs = [m for m in extractor.modules() if isinstance(m, th.nn.Conv1d) and m.kernel_size[0] > 1]
        assert [(c.kernel_size[0], c.padding[0], c.out_channels) for c in convs] == [(kernel, kernel // 2, 4)] * depth


def test_a_run_warm_started_from_another_n_starts_from_its_weights(tmp_path):
    source = train_tiny(tmp_path, "n6", "dynamics.n_segments=6", "budget=2", "ppo.policy=segments")
    assert source["status"] == "done"
    cfg = compose(
        [*TINY, "dynamics.n_segments=8", "budget=3", "ppo.policy=segments", f"ppo.init_from={tmp_path / 'n6'}"]
    )
    env = make_vec_env(EnvSpec.from_cfg(cfg), Problem.from_cfg(cfg))
    algorithm = build_algorithm(ppo_settings(cfg), cfg.seed, env, tmp_path / "n8")
    checkpoint.warm_start(algorithm, tmp_path / "n6")
    _, params, _ = load_from_zip_file(tmp_path / "n6" / "model.zip", device="cpu", load_data=False)
    for key, value in algorithm.policy.state_dict().items():
        assert th.equal(value, params["policy"][key]), key
    record = train_tiny(
        tmp_path, "n8", "dynamics.n_segments=8", "budget=3", "ppo.policy=segments", f"ppo.init_from={tmp_path / 'n6'}"
    )
    assert record["status"] == "done" and record["config"].count("X") == 3


@pytest.mark.parametrize(
    "extra, words",
    [
        (["ppo.policy=conv"], "ppo.policy='conv' is unknown"),
        (["ppo.policy=segments"], "needs the placement env"),  # no budget: the paper env
        (["budget=2", "ppo.policy=segments", "ppo.segment_channels=0"], "ppo.segment_channels=0"),
        (["budget=2", "ppo.policy=segments", "ppo.segment_kernel=4"], "ppo.segment_kernel=4 must be odd"),
        (["budget=2", "ppo.policy=segments", "ppo.segment_depth=0"], "ppo.segment_depth=0 must be >= 1"),
        (["budget=2", "ppo.init_from=nowhere"], "ppo.init_from=nowhere: no model.zip"),
    ],
)
def test_bad_policy_settings_are_one_line_exit_2_and_no_run_dir(tmp_path, monkeypatch, extra, words):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["train", *SHORT, *extra])
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and words in lines[0], result.output
    assert not (tmp_path / "runs").exists()


def test_an_mlp_policy_from_another_n_is_refused_in_one_line(tmp_path, monkeypatch):
    train_tiny(tmp_path, "n6", "dynamics.n_segments=6", "budget=2")
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(
        app,
        [
            "train",
            *TINY,
            "dynamics.n_segments=8",
            "budget=2",
            f"ppo.init_from={tmp_path / 'n6'}",
            f"hydra.run.dir={tmp_path / 'n8'}",
        ],
    )
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and "does not fit this run's" in lines[0], result.output
    assert not (tmp_path / "n8").exists()
