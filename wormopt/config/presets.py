"""Presets shipped in ``conf/``, read as data. The YAML files are the one home of what they hold (the mask
presets, the study's target rows): Hydra composes them (``mask=center2``, ``target=study``) and the report and
``--help`` read the very same files, so nothing is copied into Python."""

from __future__ import annotations

from functools import cache
from typing import Any

from wormopt import yamlfile
from wormopt.config.compose import CONF_DIR


def read(group: str, name: str) -> Any:
    """``conf/GROUP/NAME.yaml`` as plain data (no composition: the file as shipped)."""
    return yamlfile.load((CONF_DIR / group / f"{name}.yaml").read_text())


@cache
def mask_presets() -> dict[str, tuple[int, ...]]:
    """Preset name -> its masked segments (1-based): ``none`` first, then the others by name."""
    names = sorted((p.stem for p in (CONF_DIR / "mask").glob("*.yaml")), key=lambda n: (n != "none", n))
    return {n: tuple(int(s) for s in read("mask", n)["segments"]) for n in names}
