import pytest

from wormopt.model.params import WormModel


@pytest.fixture(scope="session")
def model() -> WormModel:
    return WormModel()


@pytest.fixture(scope="session")
def short_model() -> WormModel:
    """Two gait cycles: enough to exercise everything, cheap to run."""
    return WormModel().with_(sim={"warmup_cycles": 1, "measure_cycles": 1})
