"""wormopt: reproducible design studies of actuator configurations for a segmented soft robot."""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("wormopt")
except _metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

from wormopt import determinism

determinism.pin()  # before anything below imports torch (docs/reproducibility.md)
