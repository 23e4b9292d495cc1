import numpy as np
import pytest

from wormopt.model.params import WormModel


@pytest.fixture(scope="session")
def model() -> WormModel:
    return WormModel()


@pytest.fixture(scope="session")
def short_model() -> WormModel:
    """Two gait cycles: enough to exercise everything, cheap to run."""
    return WormModel().with_(sim={"warmup_cycles": 1, "measure_cycles": 1})


def full(n: int = 11) -> np.ndarray:
    return np.ones(n, dtype=bool)
