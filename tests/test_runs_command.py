"""``wormopt runs``: every run under the roots once, its setting, result and directory; filters."""

import io
import json
import shutil

import pandas as pd
from test_report import write_run
from typer.testing import CliRunner

from wormopt.cli.main import app


def _tree(tmp_path):
    """Two settings of budget 5, a full-actuation run, an oracle and a simulate run, a failed and a killed run,
    and a sweep job that skipped because budget 5 seed 0 was done."""
    root = tmp_path / "runs"
    write_run(root, "train/a", ["budget=5", "seed=0"], velocity_mps=0.0663, oracle_velocity_mps=0.0663, gap=0.0)
    write_run(root, "train/b", ["budget=5", "seed=0", "ppo.total_timesteps=30000"], velocity_mps=0.05, gap=0.25)
    write_run(root, "train/c", [], velocity_mps=0.12, oracle_velocity_mps=0.12, gap=0.0)
    oracle = write_run(root, "oracle/o", ["mask=center2"])
    (oracle / "result.json").write_text(
        json.dumps(
            {"command": "oracle", "status": "done", "constraint": "mask=6,7", "oracle_config": "XXXXX..XXXX",
             "oracle_velocity_mps": 0.0693, "n_configs": 512}
        )
    )  # fmt: skip
    simulate = write_run(root, "simulate/s", ["config=XXXXXXXXXXX"])
    (simulate / "result.json").write_text(
        json.dumps({"command": "simulate", "status": "done", "config": "XXXXXXXXXXX", "velocity_mps": 0.1214})
    )
    failed = write_run(root, "train/f", ["budget=2"])
    (failed / "result.json").write_text(json.dumps({"command": "train", "status": "failed", "error": "boom"}))
    (root / "train" / "killed" / ".hydra").mkdir(parents=True)
    (root / "sweep" / "0").mkdir(parents=True)
    marker = {"command": "sweep-job", "status": "skipped", "existing_run": str(root / "train" / "a")}
    (root / "sweep" / "0" / "result.json").write_text(json.dumps(marker))
    return root


def _invoke(*args):
    return CliRunner().invoke(app, ["runs", *map(str, args)], prog_name="wormopt")


def _csv(*args):
    out = _invoke(*args, "--csv")
    assert out.exit_code == 0, out.output
    return pd.read_csv(io.StringIO(out.stdout), dtype=str, keep_default_na=False)


def test_every_run_is_listed_once_with_its_status_setting_and_result(tmp_path):
    root = _tree(tmp_path)
    rows = _csv(root)
    # seven directories; the skipped sweep job is no row of its own, it points to train/a
    assert [r.rsplit("/runs/", 1)[1] for r in rows["run_dir"]] == [
        "oracle/o",
        "simulate/s",
        "train/a",
        "train/b",
        "train/c",
        "train/f",
        "train/killed",
    ]
    assert list(rows["status"]) == ["done", "done", "done", "done", "done", "failed", "incomplete"]
    assert list(rows["command"]) == ["oracle", "simulate", "train", "train", "train", "train", ""]
    assert list(rows["constraint"]) == ["mask=6,7", "full", "budget=5", "budget=5", "full", "budget=2", ""]
    # the only setting key that differs among the runs, a column of its own (empty: no config saved)
    assert list(rows["ppo.total_timesteps"]) == ["40000", "40000", "40000", "30000", "40000", "40000", ""]
    assert rows.loc[2, "velocity_mps"] == "0.0663" and rows.loc[3, "gap"] == "0.25"
    table = _invoke(root)
    assert table.exit_code == 0
    lines = table.stdout.splitlines()
    line_a = next(line for line in lines if "train/a" in line)
    assert "ppo.total_timesteps=40000" in line_a and "XXXXX...... 0.0663 m/s" in line_a and "gap 0.0%" in line_a
    assert "(+1 sweep job)" in line_a
    assert "optimum XXXXX..XXXX 0.0693 m/s" in next(line for line in lines if "oracle/o" in line)
    assert "boom" in next(line for line in lines if "train/f" in line)
    assert "XXXXXXXXXXX 0.1214 m/s" in next(line for line in lines if "simulate/s" in line)
    assert "5 done, 1 failed, 1 incomplete" in table.stdout


def test_filters_on_result_fields_and_dotted_config_keys(tmp_path):
    root = _tree(tmp_path)
    assert list(_csv(root, "status=done", "command=train")["constraint"]) == ["budget=5", "budget=5", "full"]
    budget5 = _csv(root, "budget=5", "ppo.total_timesteps=30000")
    assert list(budget5["run_dir"].str.rsplit("/", n=1).str[1]) == ["b"]
    # among the listed runs no setting differs any more: no setting column
    assert "ppo.total_timesteps" not in budget5.columns
    assert list(_csv(root, "masked=[6,7]")["command"]) == ["oracle"]
    assert list(_csv(root, "constraint=full")["velocity_mps"]) == ["0.1214", "0.12"]  # simulate, train
    records = json.loads(_invoke(root, "gap=0.0", "--json").stdout)
    assert [(r["constraint"], r["velocity_mps"], r["sweep_jobs"] != []) for r in records] == [
        ("budget=5", 0.0663, True),
        ("full", 0.12, False),
    ]


def test_no_match_says_no_runs_and_an_unknown_key_is_one_line_exit_2(tmp_path):
    root = _tree(tmp_path)
    none = _invoke(root, "budget=7")
    assert none.exit_code == 0 and none.stdout.strip() == "no runs"
    typo = _invoke(root, "ppo.total_timestep=30000")
    assert typo.exit_code == 2 and len(typo.stderr.strip().splitlines()) == 1
    assert "ppo.total_timestep" in typo.stderr
    missing = _invoke(tmp_path / "nope")
    assert missing.exit_code == 2 and "no such directory" in missing.stderr


def test_csv_writes_masks_and_sweep_jobs_as_a_user_types_them(tmp_path):
    rows = _csv(_tree(tmp_path), "status=done")
    assert list(rows["masked"]) == ["[6,7]", "[]", "[]", "[]", "[]"]
    assert [j.rsplit("/runs/", 1)[-1] for j in rows["sweep_jobs"]] == ["", "", "sweep/0", "", ""]


def test_a_sweep_job_whose_run_is_gone_is_listed_with_where_it_pointed(tmp_path):
    root = _tree(tmp_path)
    shutil.rmtree(root / "train" / "a")
    rows = _csv(root, "command=sweep-job")
    assert list(rows["status"]) == ["skipped"]
    assert list(rows["result"]) == [f"skipped: points to {root / 'train' / 'a'}, which is gone"]


def test_a_running_record_is_listed_running_while_its_owner_lives_and_dead_after(tmp_path):
    from wormopt.record.life import claim

    run_dir = write_run(tmp_path / "runs", "train/r", ["budget=3"], status="running")
    runner = CliRunner()

    def status():
        out = runner.invoke(app, ["runs", str(tmp_path / "runs"), "--json"], prog_name="wormopt")
        assert out.exit_code == 0, out.output
        return [row["status"] for row in json.loads(out.output)]

    with claim(run_dir) as held:  # this process owns the run, as a live trainer does
        assert held and status() == ["running"]
    assert status() == ["dead"]  # nobody holds its lock: killed
