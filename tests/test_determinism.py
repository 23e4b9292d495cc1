"""Training's numbers do not depend on the host's instruction set (docs/reproducibility.md): importing wormopt
pins torch's, MKL's and oneDNN's dispatch over whatever the environment held, so runs started under other
pre-set capabilities save bitwise the same policy, and only a torch that computed before wormopt differs."""

import io
import json
import os
import subprocess
import sys
import zipfile

import pytest
import torch as th
from settings import TINY, train_tiny

from wormopt.determinism import IDLE_THREADS, PINNED

BUDGET = "budget=3"
RUN = [*TINY, BUDGET]  # 3 updates of 4 envs x 8 steps
# values a host or a user may have set: native AVX2 kernels, MKL's own branch, oneDNN below the pinned ISA
NATIVE = {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AUTO", "ONEDNN_MAX_CPU_ISA": "SSE41"}
# presets a host or a user may have set, each run in a fresh interpreter; the baseline is a run in the test's own
# process, where wormopt was imported before torch computed (conftest.py), with nothing preset for it
PRESETS = {"avx2": NATIVE, "default": {"ATEN_CPU_CAPABILITY": "default"}}
# the control: torch chooses its kernels (and MKL its branch) under NATIVE before wormopt is imported
TORCH_FIRST = "import torch; torch.ones(4, 4).mm(torch.ones(4, 4)).tanh(); "
MAIN = "import runpy; runpy.run_module('wormopt.cli.main', run_name='__main__')"


def environment(preset: dict) -> dict:
    """This process's environment without the pinned variables (importing wormopt set them here), plus ``preset``."""
    return {**{k: v for k, v in os.environ.items() if k not in {**PINNED, **IDLE_THREADS}}, **preset}


def start(cwd, preset: dict, *overrides: str, first: str = "") -> subprocess.Popen:
    """``wormopt train`` in a fresh interpreter with ``preset`` in its environment (``first`` runs before wormopt)."""
    cwd.mkdir()
    args = [sys.executable, "-c", first + MAIN, "train", *RUN, *overrides, "hydra.run.dir=run"]
    return subprocess.Popen(args, cwd=cwd, env=environment(preset), stderr=subprocess.PIPE, text=True)


def finished(proc: subprocess.Popen, cwd) -> tuple[dict, dict, str]:
    """The run's policy weights as bytes by name, its record and its stderr."""
    _, err = proc.communicate(timeout=900)  # seconds on an idle machine; generous for a loaded one
    assert proc.returncode == 0, err
    return weights_of(cwd / "run"), json.loads((cwd / "run" / "result.json").read_text()), err


def weights_of(run_dir) -> dict:
    """A run's policy weights as bytes by name."""
    with zipfile.ZipFile(run_dir / "model.zip") as z:
        state = th.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    return {name: t.numpy().tobytes() for name, t in state.items()}


def outcome(record: dict) -> dict:
    return {k: record[k] for k in ("status", "config", "velocity_mps", "best_episode", "timesteps_to_optimum")}


def test_importing_wormopt_pins_the_dispatch_over_the_values_the_environment_held():
    code = (
        "import os, json, torch, wormopt; from wormopt.determinism import PINNED; "
        "print(json.dumps([torch.backends.cpu.get_cpu_capability(), {k: os.environ[k] for k in PINNED}]))"
    )
    out = subprocess.run([sys.executable, "-c", code], env=environment(NATIVE), capture_output=True, text=True)
    capability, pinned = json.loads(out.stdout)
    # torch imported but not yet computing: its kernels are still chosen under the pinned values, no warning
    assert capability == "DEFAULT" and pinned == PINNED and out.stderr == ""


@pytest.mark.parametrize("preset, policy", [({}, "PASSIVE"), ({"OMP_WAIT_POLICY": "ACTIVE"}, "ACTIVE")])
def test_importing_wormopt_lets_idle_openmp_threads_sleep_unless_the_environment_chose(preset, policy):
    code = "import os, wormopt; print(os.environ['OMP_WAIT_POLICY'])"
    out = subprocess.run([sys.executable, "-c", code], env=environment(preset), capture_output=True, text=True)
    assert out.stdout.strip() == policy and out.stderr == ""


def test_runs_under_other_preset_capabilities_save_bitwise_the_same_policy_and_configuration(tmp_path):
    mlp = {name: start(tmp_path / name, preset) for name, preset in PRESETS.items()}
    segments = start(tmp_path / "seg-avx2", NATIVE, "ppo.policy=segments")  # its convolutions run in oneDNN
    control = start(tmp_path / "torch-first", NATIVE, first=TORCH_FIRST)
    assert th.backends.cpu.get_cpu_capability() == "DEFAULT"  # the baseline's: pinned here too
    record = train_tiny(tmp_path, "here", BUDGET)
    seg_record = train_tiny(tmp_path, "seg-here", BUDGET, "ppo.policy=segments")
    weights, seg_weights = weights_of(tmp_path / "here"), weights_of(tmp_path / "seg-here")
    assert record["status"] == "done" and record["timesteps"] == 96 and len(weights) > 0
    for name, proc in mlp.items():
        other_weights, other_record, other_err = finished(proc, tmp_path / name)
        assert other_weights == weights, name
        assert outcome(other_record) == outcome(record) and "RuntimeWarning" not in other_err, name
    other_weights, other_record, _ = finished(segments, tmp_path / "seg-avx2")
    assert other_weights == seg_weights and outcome(other_record) == outcome(seg_record)
    assert seg_weights.keys() != weights.keys()  # a different network indeed
    native_weights, _, native_err = finished(control, tmp_path / "torch-first")
    # the pins are what makes them equal: torch's own choice on this host trains other weights, and says so
    assert native_weights.keys() == weights.keys() and native_weights != weights
    assert "RuntimeWarning: torch ran with its" in native_err


def test_training_without_torchs_distribution_checks_saves_bitwise_the_weights_it_saves_with_them(
    tmp_path, monkeypatch
):
    from wormopt.training import train as training

    was = th.distributions.Distribution._validate_args
    fast = train_tiny(tmp_path, "fast", "budget=3")
    assert th.distributions.Distribution._validate_args is False  # prepare_torch turned the checks off

    def with_checks(threads: int) -> None:
        th.set_num_threads(threads)
        th.distributions.Distribution.set_default_validate_args(True)

    monkeypatch.setattr(training, "prepare_torch", with_checks)
    try:
        checked = train_tiny(tmp_path, "checked", "budget=3")
        assert th.distributions.Distribution._validate_args is True
    finally:
        th.distributions.Distribution.set_default_validate_args(was)
    assert fast["status"] == checked["status"] == "done" and outcome(fast) == outcome(checked)
    weights = weights_of(tmp_path / "fast")
    assert len(weights) > 0 and weights == weights_of(tmp_path / "checked")
