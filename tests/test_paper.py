"""The paper's reported outcomes (MODEL.md section 7), nozaki2009 preset.

The claims are one table (:data:`rockslide.claims.CLAIMS`), the same that
``report.md`` states: here those on the direct runs (the claims on the maps
are checked on the quick study, ``tests/test_study.py``), then two facts
behind them checked more tightly than the paper's words allow.
"""

import numpy as np
import pytest

from rockslide.claims import CLAIMS
from rockslide.study import direct_runs


@pytest.fixture(scope="module")
def runs():
    return direct_runs()


@pytest.mark.parametrize("claim", [c for c in CLAIMS if c.needs == "runs"], ids=lambda c: c.key)
def test_claim_on_the_direct_runs(claim, runs):
    holds, said = claim.check(runs)
    assert holds, said


def test_every_claim_is_checked_somewhere():
    assert {c.needs for c in CLAIMS} == {"runs", "maps"}
    assert len({c.key for c in CLAIMS}) == len(CLAIMS) == 12


@pytest.mark.parametrize("slide", [True, False])
def test_at_half_a_hertz_nothing_slides_at_all(runs, slide):
    res = runs[(slide, 0.5)]
    assert res.status == "overturned"
    assert res.t_first_slip is None and res.summary()["slip_distance"] == 0.0


def test_in_stick_the_two_models_are_one(runs):
    # until the first slip the slide model sticks, and a sticking pivot is the no-slide
    # model's: the same steps, the same states at the same times (not merely "almost the same")
    ns, sl = runs[(False, 1.2)], runs[(True, 1.2)]
    t = np.intersect1d(ns.t[ns.t <= 0.5], sl.t[sl.t <= 0.5])
    assert len(t) >= 15 and t[-1] > 0.4
    th_ns = ns.theta[np.searchsorted(ns.t, t)]
    th_sl = sl.theta[np.searchsorted(sl.t, t)]
    assert np.max(np.abs(th_ns - th_sl)) < 1e-9
