"""A sweep run again tells a resume from a restart: which jobs resumed, from which timestep (issue 17 §8)."""

import json

from settings import ONE_UPDATE, interrupt_at
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.compose import compose
from wormopt.record.index import RunIndex
from wormopt.runs import sweep, train_task

# two rollouts of 32 timesteps (4 envs x 8 steps); Ctrl-C as the second starts leaves a resume point at 32
RUN = [*ONE_UPDATE, "ppo.total_timesteps=64"]
RESUME_POINT = 32


def test_the_sweep_table_and_the_job_records_say_which_jobs_resumed_and_from_which_timestep(tmp_path, monkeypatch):
    from wormopt.cli import render

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(render.console, "width", 200)  # a table row on one line
    index = RunIndex(tmp_path / "runs")  # as the CLI registers its runs
    sweep_dir, old = tmp_path / "runs" / "s", tmp_path / "runs" / "old"
    # job 0 (budget=2) interrupted in its own job directory, as a killed sweep leaves it; budget=3 interrupted in
    # a run of its own, which job 1 finds in the index (a job that starts from zero: tests/test_sweep.py)
    for budget, run_dir in ((2, sweep_dir / "0"), (3, old)):
        cfg = compose([*sweep.ONE_CORE, *RUN, f"budget={budget}"])
        cut = train_task.run(cfg, run_dir, callbacks=[interrupt_at(2)], progress=False, index=index).to_json()
        assert cut["status"] == "interrupted" and cut["timesteps"] == RESUME_POINT
    out = CliRunner().invoke(app, ["sweep", "budget=2,3", *RUN, f"hydra.sweep.dir={sweep_dir}"])
    assert out.exit_code == 0, out.output
    cells = [[c.strip() for c in line.split("│")[1:-1]] for line in out.stdout.splitlines() if line.startswith("│")]
    assert [row[:3] for row in cells] == [
        ["0", "budget=2", f"done, resumed from timestep {RESUME_POINT}"],
        ["1", "budget=3", f"resumed from timestep {RESUME_POINT}"],
    ]
    own, marker = (json.loads((sweep_dir / job / "result.json").read_text()) for job in "01")
    assert own["status"] == "done" and own["timesteps"] == 64 and own["resumed_from_timestep"] == RESUME_POINT
    assert marker["status"] == "resumed" and marker["resumed_from_timestep"] == RESUME_POINT
    assert marker["existing_run"] == str(old) and json.loads((old / "result.json").read_text())["timesteps"] == 64
    assert [r["resumed_from_timestep"] for r in sweep.summary(sweep_dir)] == [RESUME_POINT, RESUME_POINT]
