import numba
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


@pytest.fixture
def numba_cache(tmp_path, monkeypatch):
    """A Numba cache of the test's own (kernels compiled here leave the package's alone) and a claims folder."""
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "numba"))
    claims_dir = tmp_path / "claims"
    claims_dir.mkdir()
    return claims_dir
