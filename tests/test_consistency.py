"""The study checked against itself: centre-5 breaks the pattern rule, a consistent table has no findings,
each rule fires on a table made to break it."""

from wormopt.report.consistency import check_study, read_side, row_verdicts
from wormopt.report.study import TABLE3, TABLE4

CONSISTENT3 = {
    1: ("posterior segment only", 0.0),
    3: ("clustered in posterior-central region", 0.030),
    5: ("posterior bias", 0.066),
    7: ("nearly full, minor anterior gaps", 0.098),
    10: ("all except one anterior segment", 0.120),
    11: ("full activation", 0.121),
}
CONSISTENT4 = {
    (): ("none", "full activation", 0.121),
    (6, 7): ("center2", "symmetric around centre", 0.069),
    (5, 6, 7): ("center3", "symmetric around centre", 0.046),
    (4, 5, 6, 7, 8): ("center5", "symmetric around centre", 0.019),
}


def test_centre5_breaks_the_pattern_rule_against_budgets_3_and_5():
    findings = check_study(TABLE3, TABLE4)
    broken = [f for f in findings if f.severity == "break"]
    assert len(broken) == 1
    f = broken[0]
    assert f.rows == ("mask=4,5,6,7,8", "budget=5") and f.rule == "mask-pattern"
    # 0.070 > budget 5's 0.068 needs all 6 free segments, XXX.....XXX, which is not posterior;
    # a posterior configuration there has at most 5, and the literal reading (9-11 only) at most budget 3's 0.035
    for words in ("0.070 m/s", "0.068 m/s", "at least 6 actuators", "XXX.....XXX", "at most 5 actuators", "0.035"):
        assert words in f.message


def test_the_study_rows_other_than_centre5_break_no_rule_and_two_strain_a_strict_reading():
    findings = check_study(TABLE3, TABLE4)
    strict = {(f.rows, f.rule) for f in findings if f.severity == "strict"}
    # "symmetric ... posterior bias" contradicts itself; "strong posterior priority" behind mask 5-7 is 4
    # segments (8-11), at most budget 5's 0.068 < 0.085
    assert strict == {(("budget=5",), "pattern-words"), (("mask=5,6,7",), "mask-pattern")}
    verdicts = row_verdicts(TABLE3, TABLE4, findings)
    assert verdicts["mask=4,5,6,7,8"] == "breaks mask-pattern"
    assert verdicts["mask=5,6,7"] == "strains mask-pattern (strict reading)"
    consistent = [k for k, v in verdicts.items() if v == "consistent with the other rows"]
    assert consistent == ["budget=1", "budget=3", "budget=7", "budget=10", "budget=11", "mask=none", "mask=6,7"]


def test_a_consistent_table_gives_no_findings():
    """The default model's own oracle numbers (README results) with words that fit them."""
    assert check_study(CONSISTENT3, CONSISTENT4) == []
    assert set(row_verdicts(CONSISTENT3, CONSISTENT4, [])) == {
        "budget=1",
        "budget=3",
        "budget=5",
        "budget=7",
        "budget=10",
        "budget=11",
        "mask=none",
        "mask=6,7",
        "mask=5,6,7",
        "mask=4,5,6,7,8",
    }


def test_each_rule_fires_on_a_table_made_to_break_it():
    t3 = {**CONSISTENT3, 7: ("nearly full, minor anterior gaps", 0.060)}  # slower than 5 actuators
    assert [(f.rows, f.rule) for f in check_study(t3, CONSISTENT4)] == [(("budget=5", "budget=7"), "budget-monotone")]
    t4 = {**CONSISTENT4, (5, 6, 7): ("center3", "symmetric around centre", 0.080)}  # faster than masking 6, 7
    rules = {(f.rows, f.rule) for f in check_study(CONSISTENT3, t4)}
    assert rules == {(("mask=5,6,7", "mask=6,7"), "mask-nesting")}
    t4 = {**CONSISTENT4, (4, 5, 6, 7, 8): ("center5", "symmetric around centre", 0.110)}  # 6 free, best <= 0.098
    rules = {(f.rows, f.rule) for f in check_study(CONSISTENT3, t4)}
    assert (("mask=4,5,6,7,8", "budget=7"), "mask-bound") in rules
    assert (("mask=4,5,6,7,8", "mask=5,6,7"), "mask-nesting") in rules
    t4 = {**CONSISTENT4, (): ("none", "full activation", 0.090)}  # slower than budget 7
    rules = [(f.rows, f.rule) for f in check_study(CONSISTENT3, t4) if f.rule == "mask-bound"]
    assert rules == [
        (("mask=none", "budget=7"), "mask-bound"),
        (("mask=none", "budget=10"), "mask-bound"),
        (("mask=none", "budget=11"), "mask-bound"),
    ]
    t3 = {**CONSISTENT3, 11: ("posterior bias", 0.121)}  # 11 of 11 cannot lean back
    assert [(f.rows, f.rule) for f in check_study(t3, CONSISTENT4)] == [(("budget=11",), "pattern-words")]


def test_pattern_words_are_read_as_the_study_means_them():
    assert [read_side(TABLE3[b][0]) for b in sorted(TABLE3)] == ["posterior"] * 5 + ["central"]
    assert [read_side(w) for _, w, _ in TABLE4.values()] == ["central", "posterior", "posterior", "posterior"]
    assert read_side("anterior cluster") == "anterior" and read_side("spread out") is None


def test_markdown_has_one_verdict_line_per_study_row_and_every_finding():
    from wormopt.report.consistency import markdown

    text = markdown(TABLE3, TABLE4)
    lines = text.splitlines()
    assert len([ln for ln in lines if ln.startswith("| budget=") or ln.startswith("| mask=")]) == 10
    assert "| mask=4,5,6,7,8 | 0.070 | breaks mask-pattern |" in lines
    assert len([ln for ln in lines if ln.startswith("- **")]) == len(check_study(TABLE3, TABLE4)) == 3
