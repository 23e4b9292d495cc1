"""Sweeps: ranges, validation of every job before any starts, skipping, failures, launchers."""

import json
import subprocess
import sys

import pytest
from settings import BASIC, ONE_UPDATE, SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.errors import ConfigError
from wormopt.runs import sweep


def invoke(*args):
    return CliRunner().invoke(app, list(args), prog_name="wormopt")


def test_ranges_expand_inclusively_and_jobs_multiply():
    assert sweep.expand_ranges(["budget=1..3", "seed=0..0", "mask=center2"]) == [
        "budget=1,2,3",
        "seed=0",
        "mask=center2",
    ]
    assert len(sweep.job_overrides(sweep.expand_ranges(["budget=1..10", "seed=0..2"]))) == 30
    assert len(sweep.job_overrides(["seed=range(0,4)", "mask=choice(none,center5)"])) == 8
    with pytest.raises(ConfigError, match="needs a <= b"):
        sweep.expand_ranges(["budget=3..1"])


def test_an_infeasible_job_stops_the_sweep_before_anything_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("sweep", "budget=5..7", "mask=center5", *ONE_UPDATE)
    assert out.exit_code == 2 and "job budget=7" in out.stderr and "infeasible" in out.stderr
    assert not (tmp_path / "runs").exists()


def test_planning_a_training_sweep_checks_its_budgets_without_importing_torch_or_stable_baselines3(tmp_path):
    """The sweep's own process composes and checks every job, then hands them to the launcher's workers, which
    train: it must not pay torch's and stable-baselines3's import (about 2 s of CPU, beside the workers')."""
    script = (
        "import sys\n"
        "from wormopt.runs import sweep\n"
        "plan = sweep.plan(['budget=2,3', 'env.budgets=[]', 'ppo.policy=segments', 'hydra.sweep.dir=s'])\n"
        "print(len(plan.jobs), sorted(m for m in ('torch', 'stable_baselines3', 'sb3_contrib') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["2", "[]"]
    with pytest.raises(ConfigError, match=r"env.budgets=\[1, 2\] and budget=2: set one"):
        sweep.plan(["budget=2", "env.budgets=[1,2]", f"hydra.sweep.dir={tmp_path / 'bad'}"])  # still checked there


@pytest.mark.parametrize("sweeper, compositions", [("planned", 3), ("basic", 6)])
def test_hydra_composes_each_planned_job_once_to_launch_it_where_its_basic_sweeper_checks_it_first(
    tmp_path, monkeypatch, sweeper, compositions
):
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    composed = []
    load = ConfigLoaderImpl.load_sweep_config

    def counted(self, master_config, sweep_overrides):
        composed.append(tuple(sweep_overrides))
        return load(self, master_config, sweep_overrides)

    monkeypatch.setattr(ConfigLoaderImpl, "load_sweep_config", counted)
    monkeypatch.chdir(tmp_path)
    args = ["method=greedy", "dynamics.n_segments=6", "budget=1..3", *SHORT, BASIC, f"hydra/sweeper={sweeper}"]
    out = invoke("sweep", *args, "hydra.sweep.dir=runs/s")
    assert out.exit_code == 0 and "3 done, 0 skipped, 0 failed" in out.output, out.output
    assert len(composed) == compositions and len(set(composed)) == 3  # the plan composed each before, outside Hydra
    budgets = [json.loads((tmp_path / "runs/s" / str(i) / "result.json").read_text())["constraint"] for i in range(3)]
    assert budgets == ["budget=1", "budget=2", "budget=3"]


def test_sweep_runs_skips_what_is_done_and_forces_on_request(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # the jobs in the test's process (BASIC): a job decides to skip or to run, whichever launcher runs it
    first = invoke("sweep", "budget=2,3", *ONE_UPDATE, BASIC, "hydra.sweep.dir=runs/s1")
    assert first.exit_code == 0, first.output
    results = [json.loads((tmp_path / "runs/s1" / str(i) / "result.json").read_text()) for i in (0, 1)]
    assert [r["status"] for r in results] == ["done", "done"] and [r["constraint"] for r in results] == [
        "budget=2",
        "budget=3",
    ]
    assert "2 done, 0 skipped, 0 failed" in first.output
    assert not any("resumed_from_timestep" in r for r in results)  # ran from the start: no resume to report
    again = invoke("sweep", "budget=2,3", *ONE_UPDATE, BASIC, "hydra.sweep.dir=runs/s2")
    assert again.exit_code == 0 and "0 done, 2 skipped" in again.output
    skipped = json.loads((tmp_path / "runs/s2/0/result.json").read_text())
    assert skipped["status"] == "skipped" and skipped["existing_run"].endswith("s1/0")
    forced = invoke("sweep", "budget=2", *ONE_UPDATE, BASIC, "hydra.sweep.dir=runs/s3", "--force")
    assert forced.exit_code == 0 and "1 done, 0 skipped" in forced.output


def _as_if_older(job_dir, edit):
    """Rewrite a job's saved config with ``edit`` and its record's key to what that config gives, as a run of
    another wormopt (or another configuration) would have left them."""
    from omegaconf import OmegaConf

    from wormopt.record import settings

    saved = OmegaConf.load(job_dir / ".hydra" / "config.yaml")
    edit(saved)
    OmegaConf.save(saved, job_dir / ".hydra" / "config.yaml")
    result = json.loads((job_dir / "result.json").read_text())
    result["config_key"] = settings.digest(settings.configuration(saved))
    (job_dir / "result.json").write_text(json.dumps(result))


def test_a_sweep_continues_in_a_directory_of_runs_saved_before_newer_keys_and_refuses_other_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ("sweep", "budget=2", *ONE_UPDATE, "hydra.sweep.dir=runs/s1")
    assert invoke(*args).exit_code == 0
    job = tmp_path / "runs/s1/0"
    before = json.loads((job / "result.json").read_text())
    _as_if_older(job, lambda c: c.reward.pop("objective"))  # saved before reward.objective existed
    again = invoke(*args)
    assert again.exit_code == 0, again.output
    assert "1 done, 0 skipped, 0 failed" in again.output
    reused = json.loads((job / "result.json").read_text())  # the job's own done run, not trained again
    assert (reused["started"], reused["wall_s"], reused["config"]) == (
        before["started"],
        before["wall_s"],
        before["config"],
    )
    _as_if_older(job, lambda c: c.reward.update(objective="speed"))  # the key there, at another value
    other = invoke(*args)
    assert other.exit_code == 2
    assert other.stderr.strip().endswith(
        "holds another sweep (job 0 there has another configuration): choose a new directory"
    )


def test_a_failing_job_is_recorded_and_the_others_finish(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # soft segments: the deep gait collapses a segment at run time, the shallow one does not
    out = invoke(
        "sweep",
        "gait.a=0.2,0.97",
        "dynamics.Kp=20",
        "dynamics.Kd=1",
        "dynamics.k=5",
        *ONE_UPDATE,
        "hydra.sweep.dir=runs/f",
    )
    assert out.exit_code == 1, out.output
    statuses = [json.loads((tmp_path / "runs/f" / str(i) / "result.json").read_text()) for i in (0, 1)]
    assert statuses[0]["status"] == "done"
    assert statuses[1]["status"] == "failed" and "collapsed" in statuses[1]["error"]
    assert "1 done, 0 skipped, 1 failed" in out.output


def test_submitit_local_launcher_runs_the_same_job(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = invoke("sweep", "budget=2", *ONE_UPDATE, "hydra/launcher=submitit_local", "hydra.sweep.dir=runs/sub")
    assert out.exit_code == 0, out.output
    assert json.loads((tmp_path / "runs/sub/0/result.json").read_text())["status"] == "done"


def test_an_interrupted_run_is_resumed_by_the_next_sweep(tmp_path, monkeypatch):
    from stable_baselines3.common.callbacks import BaseCallback

    from wormopt.config.compose import compose
    from wormopt.runs import train_task

    class CtrlC(BaseCallback):
        def _on_rollout_start(self):
            if self.model._n_updates:
                raise KeyboardInterrupt

        def _on_step(self):
            return True

    from wormopt.record.index import RunIndex

    monkeypatch.chdir(tmp_path)
    overrides = [*sweep.ONE_CORE, *ONE_UPDATE, "ppo.total_timesteps=64", "budget=2"]
    old = tmp_path / "runs" / "old"
    index = RunIndex(tmp_path / "runs")  # as `wormopt train` registers its runs
    assert (
        train_task.run(compose(overrides), old, callbacks=[CtrlC()], progress=False, index=index).status.value
        == "interrupted"
    )
    out = invoke("sweep", "budget=2", *ONE_UPDATE, "ppo.total_timesteps=64", "hydra.sweep.dir=runs/s")
    assert out.exit_code == 0, out.output
    assert "1 resumed" in out.output
    resumed = json.loads((old / "result.json").read_text())
    assert resumed["status"] == "done" and resumed["timesteps"] == 64
    marker = json.loads((tmp_path / "runs/s/0/result.json").read_text())
    assert marker["status"] == "resumed" and marker["existing_run"] == str(old)
