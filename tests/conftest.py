import pytest

from wormopt.model.constraint import Constraint
from wormopt.model.params import WormModel


@pytest.fixture(scope="session")
def model() -> WormModel:
    return WormModel()


@pytest.fixture(scope="session")
def short_model() -> WormModel:
    """Two gait cycles: enough to exercise everything, cheap to run."""
    return WormModel().with_(sim={"warmup_cycles": 1, "measure_cycles": 1})


@pytest.fixture(scope="session")
def full_oracle(model):
    """Every N = 11 configuration at the defaults (the full 6 + 4 window): simulated once for every test."""
    from wormopt.simulator import oracle

    return oracle.enumerate_velocities(model, Constraint(11))
