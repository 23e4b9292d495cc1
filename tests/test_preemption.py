"""Runs survive clusters: SIGTERM is an interrupt, a killed run resumes exactly, sweeps killed at random
moments and restarted give the uninterrupted results, two sweeps never run one job twice."""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch as th
from settings import TINY
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.record.life import is_alive
from wormopt.runs.sweep import ONE_CORE
from wormopt.training.logs import segments
from wormopt.training.two_rate import TwoRateMaskablePPO

LONG = [*TINY, "ppo.total_timesteps=960"]  # 30 rollouts: long enough to be killed in the middle
WHOLE = 1280  # timesteps of a run to be killed: 40 rollouts
LONGER = [*TINY, f"ppo.total_timesteps={WHOLE}"]  # 40 rollouts: a kill after the 2nd lands mid-run on any machine
EARLY = 64  # timesteps of the resume point after which a run is killed (the 3rd rollout's start)
SWEEP = ["budget=2,3", *LONG]
COMPARED = ("status", "config", "velocity_mps", "timesteps", "timesteps_to_optimum", "best_episode", "gap_mps")


# submitit waits 15 s for the result file of a job that died without one (for a slow shared file system); the
# test's sweeps write to a local disk, where a second is plenty: set before the command runs
QUICK_SUBMITIT = "import submitit.core.core; submitit.core.core.Job._results_timeout_s = 1; "
MAIN = "import runpy; runpy.run_module('wormopt.cli.main', run_name='__main__', alter_sys=True)"


def wormopt(*args, cwd, first=""):
    """The installed command in its own session (a cluster kills a job's whole process group); ``first`` runs
    in its interpreter before the command."""
    return subprocess.Popen(
        [sys.executable, *(["-c", first + MAIN] if first else ["-m", "wormopt.cli.main"]), *args],
        cwd=cwd,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(path_glob, root, timeout=300.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if list(Path(root).glob(path_glob)):
            return True
        time.sleep(0.1)
    return False


def wait_for_resume_point(run_dir, at_least=EARLY, timeout=300.0):
    """Until the run's record says it has a resume point at ``at_least`` timesteps or later."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            if json.loads((Path(run_dir) / "result.json").read_text()).get("timesteps", 0) >= at_least:
                return True
        except (OSError, ValueError):
            pass
        time.sleep(0.02)
    return False


def outcome(run_dir):
    result = json.loads((Path(run_dir) / "result.json").read_text())
    params = TwoRateMaskablePPO.load(Path(run_dir) / "model.zip", device="cpu").policy.state_dict()
    return {k: result.get(k) for k in COMPARED}, params


def same_outcome(a, b):
    (ra, pa), (rb, pb) = outcome(a), outcome(b)
    assert ra == rb
    assert pa.keys() == pb.keys() and all(th.equal(pa[k], pb[k]) for k in pa)


def log_messages(run_dir, topic):
    from wormopt.mcap import read_messages

    return read_messages(Path(run_dir) / "training.mcap", topic)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """``train budget=3`` LONGER, never interrupted: the numbers a killed run of it must resume to."""
    run_dir = tmp_path_factory.mktemp("uninterrupted") / "run"
    out = CliRunner().invoke(app, ["train", *LONGER, "budget=3", f"hydra.run.dir={run_dir}"])
    assert out.exit_code == 0, out.output
    return run_dir


def test_sigterm_ends_a_run_as_interrupted_with_a_resume_point_and_exit_130(tmp_path):
    run_dir = tmp_path / "term"
    proc = wormopt("train", *LONGER, "budget=3", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert wait_for_resume_point(run_dir)
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=60) == 130
    record = json.loads((run_dir / "result.json").read_text())
    assert record["status"] == "interrupted" and EARLY <= record["timesteps"] < WHOLE
    assert not is_alive(run_dir) and (run_dir / "checkpoint.pt").is_file()


def test_a_killed_run_resumes_through_the_cli_to_the_uninterrupted_numbers(tmp_path, uninterrupted):
    whole, cut = uninterrupted, tmp_path / "cut"
    runner = CliRunner()
    proc = wormopt("train", *LONGER, "budget=3", f"hydra.run.dir={cut}", cwd=tmp_path)
    assert wait_for_resume_point(cut)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    killed = json.loads((cut / "result.json").read_text())
    assert killed["status"] == "running" and not is_alive(cut)  # a dead run: nobody holds its lock
    assert (cut / "training.mcap.part").is_file()
    resumed = runner.invoke(app, ["train", f"resume={cut}"])
    assert resumed.exit_code == 0, resumed.output
    same_outcome(whole, cut)
    for topic in ("/train/episode", "/train/eval", "/train/update"):
        assert log_messages(whole, topic) == log_messages(cut, topic)
    assert [s.path.name for s in segments(cut)] == ["training.mcap"]  # the lives' segments merged into one


def test_resume_refuses_overrides_that_change_the_run_allows_longer_training_and_keys_newer_than_the_run(tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    from wormopt.config.compose import compose
    from wormopt.runs import train_task

    class CtrlC(BaseCallback):
        def _on_rollout_start(self):
            if self.model._n_updates == 2:
                raise KeyboardInterrupt

        def _on_step(self):
            return True

    run_dir = tmp_path / "r"
    (run_dir / ".hydra").mkdir(parents=True)
    overrides = [*TINY, "budget=3"]
    (run_dir / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    from omegaconf import OmegaConf

    older = OmegaConf.to_container(compose(overrides))
    del older["reward"]["objective"], older["ppo"]["policy"]  # a run saved before these keys: they take defaults
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(older))
    assert (
        train_task.run(compose(overrides), run_dir, callbacks=[CtrlC()], progress=False).status.value == "interrupted"
    )
    runner = CliRunner()
    for bad, words in (
        (["budget=5"], "budget=5 would change the run (it has budget=3)"),
        (["ppo.gamma=0.9"], "ppo.gamma=0.9 would change the run"),
        (["ppo.total_timesteps=16"], "ppo.total_timesteps=16 is below the 32 timesteps"),
    ):
        out = runner.invoke(app, ["train", f"resume={run_dir}", *bad])
        assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.output
    longer = runner.invoke(app, ["train", f"resume={run_dir}", "ppo.total_timesteps=160"])
    assert longer.exit_code == 0, longer.output
    assert json.loads((run_dir / "result.json").read_text())["timesteps"] == 160


def test_a_sweep_killed_at_random_moments_and_restarted_gives_the_uninterrupted_results(tmp_path):
    (tmp_path / "chaos").mkdir()
    calm = tmp_path / "calm"  # the uninterrupted results: each job's train run (as a sweep job runs it), alone
    for job, budget in (("0", 2), ("1", 3)):
        args = [*ONE_CORE, *LONG, f"budget={budget}", f"runs_root={calm / 'runs'}", f"hydra.run.dir={calm / job}"]
        out = CliRunner().invoke(app, ["train", *args])
        assert out.exit_code == 0, out.output
    chaos_dir = tmp_path / "chaos" / "runs" / "s"
    rng = random.Random(7)
    kills = [signal.SIGKILL, signal.SIGTERM]  # a node lost, then a scheduler's preemption
    restarts = 0
    for sig in kills:
        proc = wormopt("sweep", *SWEEP, "hydra.sweep.dir=runs/s", cwd=tmp_path / "chaos")
        wait_for("*/checkpoint.pt", chaos_dir)
        time.sleep(rng.uniform(0.0, 2.0))
        os.killpg(proc.pid, sig)
        proc.wait(timeout=120)
        restarts += 1
    while True:  # restarted until done, as a requeueing scheduler does
        proc = wormopt("sweep", *SWEEP, "hydra.sweep.dir=runs/s", cwd=tmp_path / "chaos")
        if proc.wait(timeout=600) == 0:
            break
        restarts += 1
        assert restarts < 8, proc.stderr.read()
    for job in ("0", "1"):
        same_outcome(calm / job, chaos_dir / job)
        for topic in ("/train/eval", "/train/episode"):
            assert log_messages(calm / job, topic) == log_messages(chaos_dir / job, topic)


def test_two_sweeps_on_one_directory_never_run_a_job_twice(tmp_path):
    # one job at a time each (joblib runs n_jobs=1 in the sweep's own process, no workers to start): the two
    # sweeps race for the same two jobs
    one_worker = "hydra.launcher.n_jobs=1"
    procs = [wormopt("sweep", *SWEEP, one_worker, "hydra.sweep.dir=runs/s", cwd=tmp_path) for _ in range(2)]
    codes = [p.wait(timeout=600) for p in procs]
    assert 0 in codes  # the other may end while its twin still holds a job (it reports it, exit 1)
    starts = [json.loads(line)["run_dir"] for line in (tmp_path / "runs" / "index.jsonl").read_text().splitlines()]
    assert sorted(starts) == sorted(str(tmp_path / "runs" / "s" / j) for j in ("0", "1"))  # each job started once
    for job in ("0", "1"):
        assert json.loads((tmp_path / "runs" / "s" / job / "result.json").read_text())["status"] == "done"


def test_a_submitit_job_killed_and_requeued_resumes_to_the_uninterrupted_result(tmp_path, uninterrupted):
    """The SLURM path (submitit, here its local executor): the job's process is killed mid-run, as a node
    failure or a time limit without grace does, and the job is submitted again, as a requeue does."""
    (tmp_path / "cluster").mkdir()
    job = ["budget=3", *LONGER, "hydra.sweep.dir=runs/s"]
    submitit = [*job, "hydra/launcher=submitit_local"]
    first = wormopt("sweep", *submitit, cwd=tmp_path / "cluster", first=QUICK_SUBMITIT)
    run_dir = tmp_path / "cluster" / "runs" / "s" / "0"
    assert wait_for_resume_point(run_dir)
    worker = json.loads((run_dir / "result.json").read_text())["pid"]
    assert worker != first.pid  # the job runs in submitit's own process
    os.kill(worker, signal.SIGKILL)
    assert first.wait(timeout=300) != 0  # the sweep saw its job die
    assert json.loads((run_dir / "result.json").read_text())["status"] == "running" and not is_alive(run_dir)
    requeued = wormopt("sweep", *submitit, cwd=tmp_path / "cluster")
    assert requeued.wait(timeout=600) == 0, requeued.stderr.read()
    same_outcome(uninterrupted, run_dir)  # the one-job sweep's job is that train run
