"""The study's tables and the mask presets come from one home, the shipped conf/ files (wormopt.config.presets)."""

from wormopt.cli.overrides_help import MASKS
from wormopt.config.compose import compose
from wormopt.config.presets import mask_presets
from wormopt.report.study import TABLE3, TABLE4


def test_table3_reads_the_six_budgets_of_the_study_target():
    assert list(TABLE3) == [1, 3, 5, 7, 10, 11]
    assert TABLE3[5] == ("symmetric around centre, posterior bias", 0.068)
    assert [v for _, v in TABLE3.values()] == [0.012, 0.035, 0.068, 0.095, 0.112, 0.120]


def test_table4_names_each_masked_set_by_its_preset():
    assert TABLE4 == {
        (): ("none", "full activation", 0.120),
        (6, 7): ("center2", "posterior clusters with anterior fill", 0.098),
        (5, 6, 7): ("center3", "strong posterior priority", 0.085),
        (4, 5, 6, 7, 8): ("center5", "extreme posterior activation", 0.070),
    }


def test_mask_presets_are_what_hydra_composes_and_what_help_lists():
    assert mask_presets() == {"none": (), "center2": (6, 7), "center3": (5, 6, 7), "center5": (4, 5, 6, 7, 8)}
    assert [list(compose([f"mask={n}"]).mask.segments) for n in mask_presets()] == [
        [],
        [6, 7],
        [5, 6, 7],
        [4, 5, 6, 7, 8],
    ]
    assert MASKS == "none, center2 {6,7}, center3 {5,6,7}, center5 {4..8}; custom: mask.segments=[2,9] (1-based)"
