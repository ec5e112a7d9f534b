import numpy as np
import pytest

import rockslide as rs


@pytest.fixture(scope="session")
def nozaki():
    return {slide: rs.preset("nozaki2009", slide=slide) for slide in (True, False)}


@pytest.fixture(scope="session")
def block():
    return rs.preset("housner-block")


def rest_with_tilt(model, theta, s1=0.0, s2=None):
    """A state vector for geometry tests."""
    y = model.rest_state()
    y[2] = theta
    return y


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
