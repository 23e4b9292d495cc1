"""The study's own numbers (docs/model.md §7), for the report's "study" columns, read from their one home:
the rows of ``conf/target/study.yaml`` (what ``target=study`` calibrates against) and the mask presets'
names from ``conf/mask/*.yaml``."""

from __future__ import annotations

from wormopt.config.presets import mask_presets, read

SEGMENTS = 11  # the study's robot: its rows and marks only make sense beside a worm of as many segments

_ROWS = read("target", "study")["rows"]
_PRESETS = {segments: name for name, segments in mask_presets().items()}

# budget -> (pattern in the study, velocity m/s); 11 is full activation
TABLE3: dict[int, tuple[str, float]] = {
    int(r["budget"]): (str(r["pattern"]), float(r["velocity_mps"])) for r in _ROWS if "budget" in r
}


def _masked(row: dict) -> tuple[int, ...]:
    return tuple(int(s) for s in row["mask"])


# masked segments -> (preset, configuration in the study, velocity m/s)
TABLE4: dict[tuple[int, ...], tuple[str, str, float]] = {
    _masked(r): (_PRESETS[_masked(r)], str(r["pattern"]), float(r["velocity_mps"])) for r in _ROWS if "mask" in r
}
