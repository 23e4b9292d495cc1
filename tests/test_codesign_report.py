"""wormopt report's codesign.{csv,md}: each done co-design run beside its fixed gait's optimum, read back."""

import json

import pandas as pd
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.report.build import build_report
from wormopt.report.codesign_table import COLUMNS

SMALL = [*SHORT, "dynamics.n_segments=5", "reward=speed", "codesign.polish=0"]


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


def test_a_whole_grid_run_over_two_keys_is_a_row_and_the_placement_map_of_its_cells(tmp_path, monkeypatch):
    from wormopt.codesign import placement_map

    monkeypatch.chdir(tmp_path)
    drawn = []
    real = placement_map.placement_map
    monkeypatch.setattr(placement_map, "placement_map", lambda rows, *a: drawn.append((rows, *a)) or real(rows, *a))
    grid = ["codesign.method=grid", "codesign.free=[gait.dphi,gait.f]", "codesign.grid=[2,2]", "codesign.gaits=4"]
    for args in (["budget=null", "oracle.shards=2", "oracle.shard=0"], ["budget=2"]):
        out = CliRunner().invoke(app, ["codesign", *SMALL, *grid, *args], prog_name="wormopt")
        assert out.exit_code == 0, out.output
    result = build_report([tmp_path / "runs"], tmp_path / "rep")
    assert [p.name for p in result["written"]] == ["codesign.csv", "codesign.md", "placement_map.png"]
    table = pd.read_csv(tmp_path / "rep" / "codesign.csv", dtype={"config": str})
    assert list(table["method"]) == ["grid"] and list(table["budget"]) == [2]  # the shard is no row of its own
    (rows, keys, budget, path) = drawn[0]
    cells = pd.read_csv(f"{table['run_dir'].iloc[0]}/grid.csv", dtype={"config": str}).to_dict("records")
    assert rows == cells and len(rows) == 4 * 6 and keys == ("gait.dphi", "gait.f") and budget == 2
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
