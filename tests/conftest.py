import pytest

from mavquad.plant.frame import load_frame


@pytest.fixture(scope="session")
def frame():
    return load_frame("quad_x")


@pytest.fixture(scope="session")
def plus_frame():
    return load_frame("quad_plus")
