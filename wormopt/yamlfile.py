"""Reading YAML the package wrote or ships (Hydra's saved configs and overrides, the presets).

PyYAML's pure-Python safe loader takes about 20 ms for a run's saved config; its libyaml loader (``CSafeLoader``,
in every PyYAML wheel) reads the same document into the same objects in a tenth of that, which a report of many
runs or a sweep's resume check pays per run. The pure-Python one stays the fallback for a PyYAML built without
libyaml.

This module imports nothing of wormopt, so every layer can use it.
"""

from __future__ import annotations

from typing import Any

import yaml

_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load(text: str) -> Any:
    """``yaml.safe_load(text)``, through libyaml where PyYAML has it."""
    return yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader, C or Python
