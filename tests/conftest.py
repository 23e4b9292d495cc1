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


@pytest.fixture(scope="session", autouse=True)
def scratch_working_directory(tmp_path_factory):
    """Every test runs from a scratch directory: commands default to ./runs for their runs, the runs' index and
    the oracle's store, and a store left in the repository would answer the next session's oracles (a fresh
    clone's tests would simulate what these read back)."""
    patch = pytest.MonkeyPatch()
    patch.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    patch.undo()
