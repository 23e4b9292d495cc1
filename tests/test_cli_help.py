"""``--help`` epilogs: a sentence stays in one paragraph, and examples keep one command a line."""

import pytest
from typer.testing import CliRunner

from wormopt.cli.main import app

runner = CliRunner()


def paragraphs(*args: str) -> list[str]:
    """The help's paragraphs (blank-line separated), each with its line breaks folded into spaces."""
    result = runner.invoke(app, [*args, "--help"], prog_name="wormopt")
    assert result.exit_code == 0, result.output
    return [" ".join(block.split()) for block in result.output.split("\n\n")]


def test_search_help_keeps_the_max_evaluations_sentence_in_one_paragraph():
    sentence = (
        "method.max_evaluations=N caps the distinct configurations simulated "
        "(presets: 100 random, anneal, ga, tpe; 1000 greedy; 100000 ppo, exhaustive)."
    )
    holding = [p for p in paragraphs("search") if "max_evaluations=N" in p]
    assert len(holding) == 1 and sentence in holding[0], holding
    assert holding[0].startswith("method=ppo|random|greedy|anneal|ga|tpe|exhaustive")


@pytest.mark.parametrize(
    ("command", "first", "last"),
    [
        (("search",), "wormopt search method=ga budget=5", "# training, as wormopt train budget=5"),
        (("sweep",), "wormopt sweep budget=1..10", "oracle.shards=4 oracle.shard=0..3"),
        (("runs",), "wormopt runs ", "wormopt runs command=train ppo.total_timesteps=30000 --csv"),
    ],
)
def test_examples_are_one_paragraph_with_a_command_a_line(command, first, last):
    result = runner.invoke(app, [*command, "--help"], prog_name="wormopt")
    block = result.output.split("Examples:\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert block[0].strip().startswith(first) and block[-1].rstrip().endswith(last), block
    assert all(line.startswith("    wormopt ") for line in block), block


def test_search_help_notes_are_whole_sentences():
    notes = [p for p in paragraphs("search") if p.startswith(("Cost:", "An interrupted search"))]
    assert notes == [
        "Cost: evaluations = distinct configurations simulated, cycles = the gait cycles behind them; the run "
        "directory gets anytime.csv, search.mcap (/search/anytime, /worm/*) and result.json.",
        "An interrupted search is not resumed: run it again, it starts from zero.",
    ]
