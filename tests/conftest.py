import pytest
from threadpoolctl import threadpool_limits

# The numerically sensitive tests: they fit (L-BFGS-B, EM, ML-II), factorise or integrate, so their
# results depend on the BLAS kernel's summation order. `.ci/run` runs them again under other OpenBLAS
# kernels (`pytest -m numerics`), the failures a new user on another machine meets first. A test
# elsewhere joins with `@pytest.mark.numerics`; whole modules and single tests are listed here.
NUMERICS_MODULES = frozenset({"test_gp.py", "test_clfdm.py", "test_seds.py", "test_integrate.py"})
NUMERICS_TESTS = frozenset({"test_core.py::test_conformance_of_every_registered_method"})


def pytest_collection_modifyitems(config, items):
    for item in items:
        name = item.path.name
        if name in NUMERICS_MODULES or f"{name}::{item.originalname}" in NUMERICS_TESTS:
            item.add_marker(pytest.mark.numerics)


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas():
    # The matrices here are small: BLAS threads gain nothing, and oversubscribed OpenBLAS threads
    # (other jobs on the same two cores) can slow them down by orders of magnitude.
    with threadpool_limits(limits=1, user_api="blas"):
        yield
