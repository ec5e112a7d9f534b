import numpy as np
import pytest

import rockslide as rs


@pytest.fixture(scope="session")
def nozaki():
    return {slide: rs.preset("nozaki2009", slide=slide) for slide in (True, False)}


@pytest.fixture(scope="session")
def block():
    return rs.preset("housner-block")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
