"""The README's included blocks: committed report files, pasted between markers and refreshed by one command.

A block is ``<!-- include: PATH -->`` ... ``<!-- end include -->`` (PATH relative to the repository), optionally
with a view after a ``|``:

- no view: the file's text as it is;
- ``columns: A; B; ...``: the file's headings and Markdown tables, each table cut to the named columns (``;``
  separates them: column names hold commas); the prose is left out, it describes every column;
- ``methods summary``: a bench/methods.csv as one line per problem, PPO beside the classical methods.

``python -m wormopt.report.readme [PAGE...] [--check]``, run at the repository's root, rewrites the stale blocks
of README.md and docs/*.md (``make readme``), or with ``--check`` names them and exits 1; tests/test_readme.py
fails on a stale block.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pandas as pd

from wormopt.record.files import write_atomic
from wormopt.report.methods_table import SIMULATED_LABEL

BLOCK = re.compile(r"<!-- include: (?P<path>\S+)(?: \| (?P<view>[^>]*?))? -->\n(?P<body>.*?)<!-- end include -->", re.S)
PPO = "ppo"
ORACLE_METHOD = "exhaustive"  # the answer key run as a method: not a rival of the searches


@dataclass(frozen=True)
class Block:
    path: str
    view: str
    body: str


def blocks(text: str) -> list[Block]:
    return [Block(m["path"], m["view"] or "", m["body"]) for m in BLOCK.finditer(text)]


def _cells(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


def columns(text: str, names: list[str]) -> str:
    """Headings and tables of a Markdown file, each table cut to ``names`` (all must be there), in that order."""
    out: list[str] = []
    keep: list[int] | None = None
    for line in text.splitlines():
        if line.startswith("#"):
            out += [line, ""]
        elif line.startswith("|"):
            cells = _cells(line)
            if keep is None:  # a table's header
                missing = [n for n in names if n not in cells]
                if missing:
                    raise ValueError(f"no column {', '.join(map(repr, missing))} in the table")
                keep = [cells.index(n) for n in names]
            kept = [cells[i] for i in keep]
            rule = all(set(c) <= set("-:") and c for c in kept)  # keep the source's |---| style
            out.append("|" + "".join(f"{c}|" for c in kept) if rule else "| " + " | ".join(kept) + " |")
        elif keep is not None:  # the line after a table ends it
            keep = None
            out.append("")
    return "\n".join(out).strip() + "\n"


def _count(value: float) -> str:
    return f"{value:,.0f}"


def _to_1pct(row: pd.Series) -> str:
    """Evaluations until the best so far was within 1 %, median / max over seeds, or how many seeds got there."""
    reached, runs = (int(x) for x in str(row["reached_1pct"]).split("/"))
    if reached == runs:
        return f"{_count(float(row['evaluations_to_1pct_median']))} / {_count(float(row['evaluations_to_1pct_max']))}"
    return f"not reached ({reached}/{runs}; median gap {row['median_gap']:.1%})"


SUMMARY_HEAD = [
    "problem",
    "truth",
    "cap",
    "local optima",
    "best classical, to 1 %",
    "greedy, to 1 %",
    "PPO, to 1 %",
    "PPO's answer within 1 % / at the truth",
    "PPO best simulated, to 1 %",
]


def _fastest(rows: pd.DataFrame) -> str:
    """The classical method every seed of which got within 1 %, in the fewest evaluations (median, then max)."""
    classical = rows[~rows["method"].isin([PPO, PPO + SIMULATED_LABEL, ORACLE_METHOD])]
    done = classical[classical["reached_1pct"].map(lambda s: len(set(s.split("/"))) == 1)]
    if done.empty:
        return "none"
    speed = done[["evaluations_to_1pct_median", "evaluations_to_1pct_max"]].apply(pd.to_numeric)  # CSV: text too
    best = done.loc[speed.sort_values(list(speed.columns), kind="stable").index[0]]
    return f"{best['method']} {_to_1pct(best)}"


def methods_summary(text: str) -> str:
    """A methods CSV as a line per problem: the classical method fastest to 1 %, greedy, PPO's policy, PPO's
    final answers and PPO read as a search (its best simulated configuration)."""
    from io import StringIO

    table = pd.read_csv(StringIO(text), dtype={"truth_config": str, "reached_1pct": str})
    out = ["| " + " | ".join(SUMMARY_HEAD) + " |", "|" + "---|" * len(SUMMARY_HEAD)]
    for problem, rows in table.groupby("problem", sort=False):
        by = rows.set_index("method")
        ppo, first = by.loc[PPO], rows.iloc[0]
        runs = int(ppo["n_runs"])
        within, at = round(ppo["frac_within_1pct"] * runs), round(ppo["frac_at_truth_config"] * runs)
        simulated = by.loc[PPO + SIMULATED_LABEL] if PPO + SIMULATED_LABEL in by.index else None
        cells = [
            str(problem),
            "oracle" if first["truth"] == "oracle" else "best found",
            _count(float(first["max_evaluations"])),
            "-" if pd.isna(first["local_optima"]) else str(int(first["local_optima"])),
            _fastest(rows),
            _to_1pct(by.loc["greedy"]) if "greedy" in by.index else "",
            _to_1pct(ppo),
            f"{within}/{runs} / {at}/{runs}",
            "" if simulated is None else _to_1pct(simulated),
        ]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


VIEWS: dict[str, Callable[[str, str], str]] = {
    "": lambda text, _: text,
    "columns": lambda text, arg: columns(text, [name.strip() for name in arg.split(";")]),
    "methods summary": lambda text, _: methods_summary(text),
}


def render(block: Block, root: Path) -> str:
    """What ``block`` should hold: its file's text under its view."""
    name, _, arg = block.view.partition(":")
    if name.strip() not in VIEWS:
        raise ValueError(f"{block.path}: unknown view {block.view!r}; known: {', '.join(v for v in VIEWS if v)}")
    text = (root / block.path).read_text()
    return VIEWS[name.strip()](text, arg).strip() + "\n"


def stale(text: str, root: Path) -> list[str]:
    """The blocks of ``text`` whose body differs from their file's view (as ``PATH | view``)."""
    return [f"{b.path} | {b.view}".rstrip(" |") for b in blocks(text) if b.body != render(b, root)]


def refresh(text: str, root: Path) -> str:
    def body(m: re.Match[str]) -> str:
        start, end = m.start("body") - m.start(), m.end("body") - m.start()
        return m[0][:start] + render(Block(m["path"], m["view"] or "", m["body"]), root) + m[0][end:]

    return BLOCK.sub(body, text)


def main(argv: list[str]) -> int:
    """Refresh (or with ``--check`` only name) the stale blocks of the pages named, README.md and docs/*.md by
    default; PATHs in blocks are relative to the working directory, the repository's root."""
    check = "--check" in argv
    root = Path.cwd()
    pages = [Path(a) for a in argv if a != "--check"] or [Path("README.md"), *sorted(Path("docs").glob("*.md"))]
    failed = 0
    for page in pages:
        text = page.read_text()
        try:
            old = stale(text, root)
        except (OSError, ValueError) as exc:
            print(f"{page}: {exc}", file=sys.stderr)
            return 2
        if check:
            for name in old:
                print(f"{page}: stale block {name}: run make readme", file=sys.stderr)
            failed += len(old)
        elif old:
            write_atomic(page, refresh(text, root))
            print(f"{page}: {len(old)} of {len(blocks(text))} blocks refreshed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
