"""The study checked against itself: rules that need no model, only the study's own rows.

If a masked segment behaves like an unchosen one, every configuration a mask allows is also a candidate
for the budget with as many actuators, so

- ``budget-monotone``: the best velocity does not decrease with more actuators (a budget row's best
  configuration plus one more actuator is assumed no slower; the study's rows must at least agree);
- ``mask-nesting``: masking more segments only removes candidates, so it cannot be faster;
- ``mask-bound``: a mask that leaves f segments is at most as fast as the best budget row with >= f
  actuators (by the first rule), and the unmasked optimum is at least as fast as every budget row;
- ``mask-pattern``: the velocity needs some number of actuators (more than any budget row that is
  slower); the pattern words must fit a configuration the mask allows with that many. Read leniently:
  ``posterior`` is a mean active segment behind the middle (bias > 0), so a finding is a definite break;
  ``strict`` findings add the reading "only segments behind the mask";
- ``pattern-words``: a budget row's words must fit a configuration with that many actuators, and
  "symmetric" (mirror image, bias exactly 0) contradicts a posterior or anterior bias.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wormopt.model import configuration


@dataclass(frozen=True)
class Finding:
    """``rows``: labels of the rows involved (``budget=5``, ``mask=4,5,6,7,8``); ``rule``: one of the
    module's rule names; ``severity``: ``break`` (no reading saves it) or ``strict`` (the literal reading
    of the words breaks, a lenient one does not); ``message``: the argument in words, with the numbers."""

    rows: tuple[str, ...]
    rule: str
    message: str
    severity: str = "break"


def mask_label(masked: tuple[int, ...]) -> str:
    return "mask=" + (",".join(map(str, masked)) if masked else "none")


def read_side(words: str) -> str | None:
    """Where the words put the active segments: posterior, anterior, central, or None (no claim)."""
    w = words.lower()
    if "full activation" in w:
        return "central"
    if "anterior" in w and ("gap" in w or "except" in w):
        return "posterior"  # the missing segments are at the front
    if "posterior" in w:
        return "posterior"
    if "anterior" in w:
        return "anterior"
    if any(s in w for s in ("symmetric", "centre", "center", "central")):
        return "central"
    return None


def _fits(side: str | None, active: np.ndarray) -> bool:
    if side is None:
        return True
    bias = configuration.pattern(active).posterior_bias
    return bias > 0 if side == "posterior" else bias < 0 if side == "anterior" else abs(bias) <= 0.1


def _upper(budgets: dict[int, float], k: int) -> tuple[int, float] | None:
    """Best-velocity bound for k actuators: the slowest listed budget >= k (budget-monotone)."""
    above = [(b, v) for b, v in budgets.items() if b >= k]
    return min(above, key=lambda bv: bv[1]) if above else None


def _needed(budgets: dict[int, float], velocity: float, free: int) -> int:
    """Fewest actuators whose budget bound reaches ``velocity`` (free + 1 if none does)."""
    for k in range(0, free + 1):
        bound = _upper(budgets, k)
        if k == 0 and velocity > 0:
            continue  # no actuator, no motion
        if bound is None or bound[1] >= velocity:
            return k
    return free + 1


def check_study(table3: dict, table4: dict, n_segments: int = 11) -> list[Finding]:
    """Findings for the study's Table 3 (budget -> (words, v)) and Table 4 (masked tuple -> (preset, words, v)),
    velocities in m/s, in the order: budget rows, pattern words, mask rows."""
    budgets = {int(b): float(v) for b, (_, v) in table3.items()}
    words3 = {int(b): str(w) for b, (w, _) in table3.items()}
    masks = {tuple(sorted(m)): (str(w), float(v)) for m, (_, w, v) in table4.items()}
    out: list[Finding] = []
    order = sorted(budgets)
    for lo, hi in zip(order, order[1:]):
        if budgets[lo] > budgets[hi]:
            out.append(
                Finding(
                    (f"budget={lo}", f"budget={hi}"),
                    "budget-monotone",
                    f"{hi} actuators at {budgets[hi]:.3f} m/s are slower than {lo} at {budgets[lo]:.3f} m/s, "
                    f"although the best {lo}-actuator configuration plus {hi - lo} more is a {hi}-actuator candidate",
                )
            )
    for b in order:
        out.extend(_budget_words(b, words3[b], n_segments))
    for m, (words, v) in masks.items():
        out.extend(_mask_rows(m, words, v, budgets, masks, n_segments))
    return out


def _budget_words(b: int, words: str, n: int) -> list[Finding]:
    side, label = read_side(words), f"budget={b}"
    out = []
    configs = configuration.enumerate_configs(n, budget=b)
    if not any(_fits(side, c) for c in configs):
        out.append(
            Finding((label,), "pattern-words", f"no configuration with {b} actuators is {side}, as {words!r} says")
        )
    w = words.lower()
    if "symmetric" in w and ("posterior" in w or "anterior" in w) and "bias" in w:
        out.append(
            Finding(
                (label,),
                "pattern-words",
                f"{words!r}: a mirror-symmetric configuration has its mean active segment exactly at the middle, "
                "so it cannot also have a posterior or anterior bias (read as 'nearly symmetric' it can)",
                "strict",
            )
        )
    return out


def _mask_rows(
    m: tuple[int, ...], words: str, v: float, budgets: dict[int, float], masks: dict, n: int
) -> list[Finding]:
    label, free = mask_label(m), n - len(m)
    out = []
    for other, (_, v2) in masks.items():
        if set(other) < set(m) and v > v2:
            out.append(
                Finding(
                    (label, mask_label(other)),
                    "mask-nesting",
                    f"masking {label[5:]} ({v:.3f} m/s) is faster than masking only {mask_label(other)[5:]} "
                    f"({v2:.3f} m/s), yet it allows a subset of the same configurations",
                )
            )
    bound = _upper(budgets, free)
    if bound is not None and v > bound[1]:
        out.append(
            Finding(
                (label, f"budget={bound[0]}"),
                "mask-bound",
                f"{label} leaves {free} segments, so its configurations are candidates for budgets of at most "
                f"{free} actuators, whose best is at most budget {bound[0]}'s {bound[1]:.3f} m/s; "
                f"the study has {v:.3f} m/s",
            )
        )
    if not m:
        faster = [b for b, vb in budgets.items() if vb > v]
        for b in faster:
            out.append(
                Finding(
                    (label, f"budget={b}"),
                    "mask-bound",
                    f"without a mask every configuration is allowed, so {v:.3f} m/s cannot be below "
                    f"budget {b}'s {budgets[b]:.3f} m/s",
                )
            )
    out.extend(_mask_pattern(m, words, v, budgets, n))
    return out


def _mask_pattern(m: tuple[int, ...], words: str, v: float, budgets: dict[int, float], n: int) -> list[Finding]:
    side, label, free = read_side(words), mask_label(m), n - len(m)
    if side is None:
        return []
    need = _needed(budgets, v, free)
    configs = configuration.enumerate_configs(n, frozenset(m))
    counts = configs.sum(axis=1)
    fitting = [int(c.sum()) for c in configs if _fits(side, c)]
    most = max(fitting) if fitting else 0
    below = _upper(budgets, need - 1) if need >= 1 else None
    why = f"{v:.3f} m/s is more than budget {below[0]}'s {below[1]:.3f} m/s" if below else f"{v:.3f} m/s"
    strict = None  # "only the segments behind the mask", for posterior words that name no anterior part
    if side == "posterior" and m and "anterior" not in words.lower():
        behind = n - max(m)
        cap = _upper(budgets, behind)
        if behind < need and cap is not None:
            strict = (
                f"read strictly, {words!r} activates only the {behind} segments behind the mask, "
                f"at most budget {cap[0]}'s {cap[1]:.3f} m/s, below the study's {v:.3f} m/s"
            )
    if most < need:
        only = [configuration.format(c) for c in configs[counts >= need]]
        shown = ", ".join(only[:3]) + (" ..." if len(only) > 3 else "")
        cap = _upper(budgets, most)
        cap_text = f", so at most budget {cap[0]}'s {cap[1]:.3f} m/s" if cap else ""
        return [
            Finding(
                (label,) + ((f"budget={below[0]}",) if below else ()),
                "mask-pattern",
                f"{why}, so it needs at least {need} actuators; {label} allows {need}+ only as {shown or 'nothing'}, "
                f"which is not {side} as {words!r} says. A {side} configuration under this mask has at most "
                f"{most} actuators{cap_text}" + (f"; {strict}" if strict else ""),
            )
        ]
    if strict:
        return [Finding((label,), "mask-pattern", strict, "strict")]
    return []


def row_verdicts(table3: dict, table4: dict, findings: list[Finding]) -> dict[str, str]:
    """One sentence per study row: 'consistent with the other rows' or the rules it breaks. A finding is
    about its first row; the others are the rows it is argued from."""
    labels = [f"budget={b}" for b in sorted(table3)] + [mask_label(tuple(sorted(m))) for m in table4]
    out = {}
    for label in labels:
        mine = [f for f in findings if f.rows[0] == label]
        breaks = sorted({f.rule for f in mine if f.severity == "break"})
        strict = sorted({f.rule for f in mine if f.severity == "strict"})
        if not mine:
            out[label] = "consistent with the other rows"
        else:
            parts = ([f"breaks {', '.join(breaks)}"] if breaks else []) + (
                [f"strains {', '.join(strict)} (strict reading)"] if strict else []
            )
            out[label] = "; ".join(parts)
    return out


def markdown(table3: dict, table4: dict, findings: list[Finding] | None = None) -> str:
    """A report section: one line per study row with its verdict, then every finding's argument; ``findings``:
    :func:`check_study`'s for these tables, if the caller has them already."""
    if findings is None:
        findings = check_study(table3, table4)
    verdicts = row_verdicts(table3, table4, findings)
    lines = ["| study row | velocity (m/s) | consistent with the other rows? |", "|---|---|---|"]
    velocity = {f"budget={b}": v for b, (_, v) in table3.items()}
    velocity.update({mask_label(tuple(sorted(m))): v for m, (_, _, v) in table4.items()})
    for label, verdict in verdicts.items():
        lines.append(f"| {label} | {velocity[label]:.3f} | {verdict} |")
    lines.append("")
    for f in findings:
        lines.append(f"- **{', '.join(f.rows)}** ({f.rule}, {f.severity}): {f.message}.")
    return "\n".join(lines) + "\n"
