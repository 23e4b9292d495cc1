"""docs/model.md, the specification in the repository: every section the code cites exists, and the defaults its
tables state are the dataclasses' defaults."""

import dataclasses
import re
from pathlib import Path
from typing import Any

import pytest

from wormopt.config.schema import EnvConf, RewardConf
from wormopt.model.params import Dynamics, Gait, SimSettings

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "docs" / "model.md"
CITING = ("wormopt", "tests", "bench")  # where citations are looked for
SUFFIXES = {".py", ".yaml", ".yml", ".md", ".txt", ".toml"}
# "docs/model.md §4", "§5, 6", "§4 and 9", "sections 2 and 4", "§5 (paper), §6 (placement)"; a citation may wrap
# onto a comment line
CITATION = re.compile(
    r"docs/model\.md(?:'s)?[\s#]*(?:§|sections?\s)\s*"
    r"(?P<numbers>\d+(?:(?:\s*,\s*|\s+and\s+|\s*\([^)]*\),?\s*)(?:§\s*)?\d+)*)"
)
HEADING = re.compile(r"^## (\d+)\. \S", re.MULTILINE)
# the config groups whose defaults the spec's tables state, and the dataclass that holds them
GROUPS = {"dynamics": Dynamics, "gait": Gait, "sim": SimSettings, "env": EnvConf, "reward": RewardConf}


def cited_sections(text: str) -> list[int]:
    """Section numbers of every docs/model.md citation in ``text`` (parenthesised remarks are skipped)."""
    out = []
    for match in CITATION.finditer(text):
        out += [int(n) for n in re.findall(r"\d+", re.sub(r"\([^)]*\)", "", match["numbers"]))]
    return out


def citations() -> dict[str, list[int]]:
    """file (relative to the repository) -> the sections it cites."""
    found = {}
    for top in CITING:
        for path in sorted((ROOT / top).rglob("*")):
            if path.suffix in SUFFIXES and path.is_file() and path != Path(__file__).resolve():
                numbers = cited_sections(path.read_text(encoding="utf-8"))
                if numbers:
                    found[str(path.relative_to(ROOT))] = numbers
    return found


def table_defaults(text: str) -> dict[str, str]:
    """``group.field`` -> the default cell of every spec table row whose first cell is a known group's key (the
    column is the one its table's header names ``default``)."""
    out: dict[str, str] = {}
    column = None
    for line in text.splitlines():
        if not line.startswith("|"):
            column = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == "key":
            column = cells.index("default")
        key = cells[0].strip("`")
        if column is not None and "." in key and key.split(".")[0] in GROUPS:
            assert key not in out, f"{key} is stated twice"
            out[key] = cells[column]
    return out


def parse_default(cell: str) -> Any:
    """A table's default as the code would hold it: null, a list, a number or a word."""
    cell = cell.strip("`")
    if cell == "null":
        return None
    if cell == "[]":
        return []
    try:
        return int(cell)
    except ValueError:
        pass
    try:
        return float(cell)
    except ValueError:
        return cell


def test_cited_section_numbers_are_parsed_from_every_citation_form():
    text = (
        "see docs/model.md §4 and 9; docs/model.md §5, 6; docs/model.md sections 2 and 4.\n"
        "# docs/model.md §5 (paper), §6 (placement). docs/model.md's\n#  §8 options; docs/model.md §3 (Table 1)"
    )
    assert cited_sections(text) == [4, 9, 5, 6, 2, 4, 5, 6, 8, 3]


def test_every_cited_section_of_docs_model_md_exists():
    spec = SPEC.read_text(encoding="utf-8")
    headings = [int(n) for n in HEADING.findall(spec)]
    assert headings[:9] == list(range(1, 10))  # the numbering the code cites
    found = citations()
    assert sum(len(v) for v in found.values()) > 60  # the scan sees the code's citations (about 80)
    missing = {path: sorted(set(n) - set(headings)) for path, n in found.items() if set(n) - set(headings)}
    assert missing == {}


def test_parameter_table_states_every_model_parameter_with_the_dataclass_default():
    stated = table_defaults(SPEC.read_text(encoding="utf-8"))
    model_keys = {f"{g}.{f.name}" for g in ("dynamics", "gait", "sim") for f in dataclasses.fields(GROUPS[g])}
    assert model_keys <= set(stated)  # every parameter of the model is in §3's table
    assert len(stated) >= len(model_keys) + 9  # and §5, §6 state the env and reward defaults
    for key, cell in stated.items():
        group, name = key.split(".")
        assert parse_default(cell) == getattr(GROUPS[group](), name), key


@pytest.mark.parametrize("cell, value", [("null", None), ("[]", []), ("11", 11), ("1e-4", 1e-4), ("locked", "locked")])
def test_table_defaults_are_read_as_the_code_holds_them(cell, value):
    assert parse_default(cell) == value and type(parse_default(cell)) is type(value)
