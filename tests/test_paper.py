"""The paper's reported outcomes (MODEL.md section 7), nozaki2009 preset."""

import pytest

import rockslide as rs


def run(slide, f, A=11.0, **kw):
    return rs.simulate(rs.preset("nozaki2009", slide=slide), rs.Sine(A, f), 10.0, **kw)


@pytest.mark.parametrize("slide", [True, False])
def test_low_frequency_both_overturn_near_one_second_without_slide(slide):
    res = run(slide, 0.5)
    assert res.status == "overturned"
    assert 0.85 <= res.t_overturn <= 1.15  # "around t = 1.0 s"
    assert res.t_first_slip is None and res.summary()["slip_distance"] == 0.0


def test_high_frequency_no_slide_overturns_slide_keeps_rocking():
    ns = run(False, 1.2)
    sl = run(True, 1.2)
    assert ns.status == "overturned" and ns.t_overturn < 10.0
    assert sl.status == "completed" and sl.t_overturn is None
    assert sl.summary()["rocked"]
    # "the contact point slides markedly from about t = 0.5 s"
    assert 0.4 <= sl.t_first_slip <= 0.65
    assert sl.summary()["slip_distance"] > 0.1
    # "from 0 s to 0.5 s the angular displacement in both cases is almost the same"
    import numpy as np

    # (in stick the two models are one: the same steps, the same states at the same times)
    t = np.intersect1d(ns.t[ns.t <= 0.5], sl.t[sl.t <= 0.5])
    assert len(t) >= 15 and t[-1] > 0.4
    th_ns = ns.theta[np.searchsorted(ns.t, t)]
    th_sl = sl.theta[np.searchsorted(sl.t, t)]
    assert np.max(np.abs(th_ns - th_sl)) < 1e-9
