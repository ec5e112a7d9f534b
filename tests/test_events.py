"""The pure pieces of event location."""

import math

import numpy as np
import pytest
from numba import njit

from rockslide.integrate.events import bracketed_root, crossed, first_crossing, first_event


@njit(cache=True)
def _poly(t, args):
    # two roots inside (0, 1): at a and b
    a, b = args
    return -(t - a) * (t - b)


def test_sign_test_needs_a_strictly_negative_start():
    assert crossed(-1.0, 0.0)
    assert crossed(-1.0, 2.0)
    assert not crossed(0.0, 1.0)  # a root on the previous step end is not reported again
    assert not crossed(1.0, -1.0)  # downward crossings are not events


def test_bracketed_root_precision():
    r = bracketed_root(_poly, (0.3, 5.0), 0.0, 1.0, _poly(0.0, (0.3, 5.0)), _poly(1.0, (0.3, 5.0)), 1e-13)
    assert r == pytest.approx(0.3, abs=1e-12)
    assert _poly(r, (0.3, 5.0)) >= 0.0  # on the event side


def test_root_exactly_on_step_end_is_the_step_end():
    args = (1.0, 5.0)
    r = bracketed_root(_poly, args, 0.0, 1.0, _poly(0.0, args), _poly(1.0, args), 1e-13)
    assert r == 1.0


@njit(cache=True)
def _wave(t, args):
    # upward crossings at t1 and t1 + 0.5 within the one step [0, 1]
    return math.sin(4.0 * math.pi * (t - args[0]))


def _samples(ta, tb, args, n=6):
    ts = np.linspace(ta, tb, n)
    return ts, np.array([[_wave(t, args)] for t in ts])


def test_double_crossing_within_one_step_both_found():
    args = (0.2,)
    found = []
    ta, armed = 0.0, np.array([_wave(0.0, args) < 0.0])
    for _ in range(2):
        ts, G = _samples(ta, 1.0, args, n=7)
        j, mask = first_crossing(G, armed)
        assert j >= 0 and mask[0]
        root = bracketed_root(_wave, args, ts[j], ts[j + 1], G[j, 0], G[j + 1, 0], 1e-13)
        found.append(root)
        # the loop restarts at the root of a non-terminal event, disarmed
        ta, armed = root, np.array([False])
    assert found == [pytest.approx(0.2, abs=1e-12), pytest.approx(0.7, abs=1e-12)]
    # both ends of the step are on the same side: an end-point test alone misses both
    assert (_wave(0.0, args) < 0) == (_wave(1.0, args) < 0)


def test_first_crossing_arms_events_inside_the_step():
    G = np.array([[0.0, -1.0], [-0.5, -1.0], [0.2, -1.0]])
    j, mask = first_crossing(G, np.array([False, True]))
    assert j == 1 and mask.tolist() == [True, False]


def test_first_event_picks_the_earliest_root():
    roots = np.array([0.5, 0.2, math.inf, 0.1])
    mask = np.array([True, True, False, False])
    assert first_event(roots, mask) == 1
    assert first_event(roots, np.zeros(4, dtype=bool)) == -1


def test_largest_tilt_is_the_turning_point_not_the_nearest_sample():
    """On a dense output with theta(s) = s - s^2 and theta'(s) = 1 - 2 s (h = 1), the peak is 1/4 at s = 1/2."""
    from rockslide.dynamics.state import NQ, NY
    from rockslide.integrate import kernel as kn

    y0 = np.zeros(NY)
    y0[NQ + 2] = 1.0
    K = np.zeros((2, NY))
    K[0, 2] = 1.0  # theta: s - s^2
    K[1, NQ + 2] = 1.0  # theta': 1 - 2 s
    Pd = kn.pad_dense(np.array([[1.0, -1.0], [-2.0, 0.0]]))
    stats = np.zeros(kn.NSTATS)
    # samples at 0.3 and 0.9 bracket the turning point; neither is the peak
    kn.track_tilt(0.0, 1.0, y0, K, Pd, 0.3, 0.9, 0.4, -0.8, np.empty(8), stats)
    assert stats[kn.ST_MAX_THETA] == pytest.approx(0.25, abs=1e-15)
    assert stats[kn.ST_T_MAX_THETA] == pytest.approx(0.5, abs=1e-11)
    # no sign change of theta' between the samples: nothing is located
    stats2 = np.zeros(kn.NSTATS)
    kn.track_tilt(0.0, 1.0, y0, K, Pd, 0.1, 0.3, 0.8, 0.4, np.empty(8), stats2)
    assert stats2[kn.ST_MAX_THETA] == 0.0


def test_dense_output_wider_than_the_kernel_is_refused():
    from rockslide.errors import ParameterError
    from rockslide.integrate import kernel as kn

    assert kn.pad_dense(np.ones((3, 4))).shape == (3, kn.PD_DEGREE)
    with pytest.raises(ParameterError, match="Pd"):
        kn.pad_dense(np.zeros((2, kn.PD_DEGREE + 1)))


def test_the_tilt_alone_is_the_dense_outputs_tilt_to_the_bit():
    # the running maxima read (theta, theta') from dense_tilt; they must be exactly
    # the components of the full dense output (the same sums in the same order)
    from rockslide.dynamics.state import NQ, NY
    from rockslide.integrate import kernel as kn
    from rockslide.integrate.solvers import Dop853

    rng = np.random.default_rng(7)
    Pd = Dop853().tableau().Pd
    out = np.empty(NY)
    for _ in range(200):
        y0 = rng.normal(size=NY)
        K = rng.normal(size=(Pd.shape[0], NY)) * 10.0 ** rng.uniform(-6, 3)
        h = 10.0 ** rng.uniform(-8, 0)
        x = rng.uniform()
        kn.dense_eval(y0, K, Pd, h, x, out)
        assert kn.dense_tilt(y0, K, Pd, h, x) == (out[2], out[NQ + 2])


def test_the_samples_weights_made_once_give_the_dense_output_to_the_bit():
    # the interior event samples take their weights from the scratch (made once per loop call);
    # they read the positions and rates alone, and the running integrals keep the step's start
    from rockslide.dynamics.state import NQ, NY
    from rockslide.integrate import kernel as kn
    from rockslide.integrate.solvers import Dop853, Dopri5

    rng = np.random.default_rng(11)
    for solver in (Dop853(), Dopri5()):
        tab = solver.tableau()
        sc = kn.new_scratch(tab, solver.n_sub)
        assert sc.wsub.shape == (solver.n_sub, len(tab.b))
        out, ref = np.empty(NY), np.empty(NY)
        for _ in range(50):
            y0 = rng.normal(size=NY)
            K = rng.normal(size=(len(tab.b), NY)) * 10.0 ** rng.uniform(-6, 3)
            h = 10.0 ** rng.uniform(-8, 0)
            for j in range(1, solver.n_sub + 1):
                kn.dense_at(y0, K, sc.wsub[j - 1], h, out)
                kn.dense_eval(y0, K, tab.Pd, h, j / (solver.n_sub + 1.0), ref)
                assert np.array_equal(out[: 2 * NQ], ref[: 2 * NQ])
                assert np.array_equal(out[2 * NQ :], y0[2 * NQ :])


def test_the_seated_bodys_kept_pose_terms_give_the_event_values_of_a_fresh_evaluation():
    # the seated body's geometry is made once per pose (kept in the work arrays); under any
    # excitation, and after the pose or a feature changes, its event values are those of
    # fresh work arrays, to the bit
    import rockslide as rs
    from rockslide.dynamics.reduced import new_work
    from rockslide.dynamics.state import NSITE, NY, STICK
    from rockslide.integrate.events import NEV, event_values

    for name in ("housner-block", "nozaki2009"):
        model = rs.preset(name)
        P, S = model.pack()
        cs = np.full(NSITE, STICK, dtype=np.int64)
        sig = np.zeros(NSITE)
        y = np.zeros(NY)
        y[0], y[1] = model.rest
        enabled = np.ones(NEV, dtype=np.bool_)
        kept = new_work()
        rng = np.random.default_rng(3)
        for i in range(40):
            if i % 10 == 9:
                y[0] += 0.01  # another pose (the body slid)
            feat = np.array([i % 2, 0], dtype=np.int64) if name == "housner-block" else np.zeros(NSITE, dtype=np.int64)
            aX, aY = rng.normal(0.0, 8.0, size=2)
            out = []
            for wk in (kept, new_work()):
                g, yd, lam = np.empty(NEV), np.empty(NY), np.empty((NSITE, 2))
                event_values(cs, sig, feat, y, aX, aY, P, S, enabled, np.ones(NSITE, dtype=np.bool_), g, yd, lam, wk)
                out.append(g)
            assert np.array_equal(out[0], out[1]), (name, i)
