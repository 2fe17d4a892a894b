import pytest
from threadpoolctl import threadpool_limits


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas():
    # The matrices here are small: BLAS threads gain nothing, and oversubscribed OpenBLAS threads
    # (other jobs on the same two cores) can slow them down by orders of magnitude.
    with threadpool_limits(limits=1, user_api="blas"):
        yield
