import pytest

from mavquad.plant.frame import load_frame


@pytest.fixture(scope="session")
def frame():
    return load_frame("quad_x")


@pytest.fixture(scope="session")
def plus_frame():
    return load_frame("quad_plus")


@pytest.fixture(scope="session")
def dragless_frame(frame):
    """The default frame with every aerodynamic drag term zeroed, for closed-form checks."""
    aero = frame.aero.model_copy(update={"linear_drag": [0, 0, 0], "quadratic_drag": [0, 0, 0],
                                         "rotational_damping": [0, 0, 0]})
    return frame.model_copy(update={"aero": aero})
