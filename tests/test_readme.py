"""README.md and docs/: included blocks equal their committed files, every relative link resolves, and the
README stays a five-minute read that names the test command."""

import re
from pathlib import Path

import pytest

from wormopt.report import readme

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def test_every_included_block_equals_what_its_committed_file_gives():
    for page in PAGES:
        assert readme.stale(page.read_text(), ROOT) == [], f"{page.name}: stale blocks; run make readme"


def test_readme_includes_tables_3_and_4_and_the_methods_verdict():
    included = {b.path: b.view for b in readme.blocks((ROOT / "README.md").read_text())}
    assert included["reports/table3.md"].startswith("columns: actuators; learned (RL);")
    assert included["reports/table4.md"] == "" and included["bench/methods.csv"] == "methods summary"


def test_a_changed_cell_in_a_readme_block_is_named_stale_and_refresh_restores_it():
    text = (ROOT / "README.md").read_text()
    table3 = next(b for b in readme.blocks(text) if b.path == "reports/table3.md")
    last_row = [line for line in table3.body.splitlines() if line.startswith("| ")][-1]
    tampered = text.replace(table3.body, table3.body.replace(last_row, last_row[:-1] + "edited by hand |"))
    assert tampered != text
    assert readme.stale(tampered, ROOT) == ["reports/table3.md | " + table3.view]
    assert readme.refresh(tampered, ROOT) == text


def _links(page: Path) -> list[str]:
    text = re.sub(r"`[^`\n]*`", "", page.read_text())  # a link written inside code is an example, not a link
    return LINK.findall(text)


def test_every_relative_link_in_readme_and_docs_points_at_a_file_in_the_repository():
    checked = 0
    for page in PAGES:
        for target in _links(page):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue  # a web address, or an anchor in the page itself
            path = (page.parent / target.split("#", 1)[0]).resolve()
            assert path.is_relative_to(ROOT) and path.exists(), f"{page.name}: {target}"
            checked += 1
    assert checked >= 20  # the README alone links every docs page and its figures


def test_readme_is_short_and_names_make_test_as_the_test_command():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 260
    assert "make test" in text and "make reproduce" in text


def test_columns_view_cuts_a_table_to_the_named_columns_in_their_order():
    text = "### T\n\n| a | b, c | d |\n|---|---|---|\n| 1 | 2 | 3 |\n\nProse about every column.\n"
    assert readme.columns(text, ["d", "a"]) == "### T\n\n| d | a |\n|---|---|\n| 3 | 1 |\n"
    with pytest.raises(ValueError, match="no column 'e'"):
        readme.columns(text, ["a", "e"])


def test_methods_summary_of_the_committed_benchmark_reads_its_rows():
    lines = readme.methods_summary((ROOT / "bench" / "methods.csv").read_text()).splitlines()
    assert len(lines) == 2 + 8  # header, rule, the eight problems
    # N = 11 budget 5 (bench/methods.md): greedy 44 / 44 first, PPO's policy 221 / 253 (4 of 5 at the optimum),
    # PPO's best simulated 28 / 59
    assert lines[3] == (
        "| N=11 budget=5 | oracle | 462 | 2 | greedy 44 / 44 | 44 / 44 | 221 / 253 | 4/5 / 4/5 | 28 / 59 |"
    )
    assert "| anneal 81 / 123 |" in lines[6]  # N = 20 budget 10: a tie at 81 with TPE, broken by the max (123 < 275)
    assert lines[8].endswith("| not reached (0/5; median gap 20.6%) | 0/5 / 0/5 | not reached (0/5; median gap 8.1%) |")


def test_check_exits_1_and_names_a_stale_block_then_make_readme_refreshes_it(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # block paths are relative to the repository's root, where make runs
    (tmp_path / "t.md").write_text("| a | b |\n|---|---|\n| 1 | 2 |\n")
    page = tmp_path / "README.md"
    page.write_text("x\n<!-- include: t.md | columns: b -->\nold\n<!-- end include -->\ny\n")
    assert readme.main(["README.md", "--check"]) == 1
    assert capsys.readouterr().err == "README.md: stale block t.md | columns: b: run make readme\n"
    assert readme.main(["README.md"]) == 0
    assert page.read_text() == "x\n<!-- include: t.md | columns: b -->\n| b |\n|---|\n| 2 |\n<!-- end include -->\ny\n"
    assert readme.main(["README.md", "--check"]) == 0


def test_a_block_naming_a_missing_file_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "README.md").write_text("<!-- include: reports/gone.md -->\n<!-- end include -->\n")
    assert readme.main(["README.md"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("README.md: ") and "reports/gone.md" in err and err.count("\n") == 1
