"""wormopt report's codesign.{csv,md}: each done co-design run beside its fixed gait's optimum, read back."""

import json

import pandas as pd
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.report.build import build_report
from wormopt.report.codesign_table import COLUMNS

SMALL = [*SHORT, "dynamics.n_segments=5", "reward=speed"]


def test_codesign_runs_are_a_table_of_their_own_beside_the_fixed_gaits_optimum(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runs = [
        ["budget=2", "codesign.method=fixed"],
        ["budget=3", "codesign.free=[gait.dphi,gait.a]", "codesign.gaits=4"],
        ["budget=null", "codesign.placement=XX...", "codesign.failed=1", "codesign.gaits=3"],  # recovery: left out
    ]
    for args in runs:
        out = CliRunner().invoke(app, ["codesign", *SMALL, *args], prog_name="wormopt")
        assert out.exit_code == 0, out.output
    result = build_report([tmp_path / "runs"], tmp_path / "rep")  # only codesign runs: no Tables 3 and 4
    assert [p.name for p in result["written"]] == ["codesign.csv", "codesign.md"]
    table = pd.read_csv(tmp_path / "rep" / "codesign.csv", dtype={"config": str, "fixed_config": str})
    assert list(table.columns) == COLUMNS and list(table["budget"]) == [2, 3]
    for _, row in table.iterrows():
        record = json.loads(open(f"{row['run_dir']}/result.json").read())
        assert (row["method"], row["config"], row["score"]) == (record["method"], record["config"], record["score"])
        assert (row["fixed_config"], row["fixed_score"]) == (record["fixed_config"], record["fixed_score"])
        assert row["placement_changed"] == (record["config"] != record["fixed_config"])
        assert row["evaluations"] == record["evaluations"]
    fixed = table.iloc[0]
    assert fixed["method"] == "fixed" and fixed["gain"] == 0 and not fixed["placement_changed"]
    md = (tmp_path / "rep" / "codesign.md").read_text()
    assert f"`{fixed['config']}`" in md and "| speed | 2 | fixed |" in md
