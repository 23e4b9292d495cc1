"""The study's own numbers (docs/model.md §7), for the report's "study" columns."""

from __future__ import annotations

SEGMENTS = 11  # the study's robot: its rows and marks only make sense beside a worm of as many segments

# budget -> (pattern in the study, velocity m/s); 11 is full activation
TABLE3 = {
    1: ("posterior segment only", 0.012),
    3: ("clustered in posterior-central region", 0.035),
    5: ("symmetric around centre, posterior bias", 0.068),
    7: ("nearly full, minor anterior gaps", 0.095),
    10: ("all except one anterior segment", 0.112),
    11: ("full activation", 0.120),
}

# masked segments -> (preset, configuration in the study, velocity m/s)
TABLE4 = {
    (): ("none", "full activation", 0.120),
    (6, 7): ("center2", "posterior clusters with anterior fill", 0.098),
    (5, 6, 7): ("center3", "strong posterior priority", 0.085),
    (4, 5, 6, 7, 8): ("center5", "extreme posterior activation", 0.070),
}
