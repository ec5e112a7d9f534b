"""Python API: presets, validation, excitations, results, the augmented system."""

import json
import math
import pickle

import numpy as np
import pandas as pd
import pytest

import rockslide as rs
from rockslide.model import Arc, Body, Line, Model, Point, Site

SUMMARY_KEYS = {
    "status", "t_end", "rocked", "t_rock", "overturned", "t_overturn", "max_abs_theta", "slipped",
    "t_first_slip", "n_impacts", "slip_distance", "max_constraint_residual", "t_first_negative_lam_n", "events",
}  # fmt: skip


def test_readme_example_and_result_object():
    model = rs.preset("nozaki2009", slide=True)
    res = rs.simulate(model, rs.Sine(amplitude=11.0, frequency=1.2), duration=10.0)
    assert res.status == "completed" and res.success and res.message
    s = res.summary()
    assert SUMMARY_KEYS <= set(s)
    json.dumps(s)  # plain types only
    assert all({"t", "kind", "site"} <= set(e) for e in s["events"])
    df = res.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    for col in ("t", "X", "Y", "theta", "Xd", "Yd", "thetad", "state", "pivot", "s1", "s2", "lam_n", "lam_t",
                "moment", "aX"):  # fmt: skip
        assert col in df.columns
    assert np.all(np.diff(df["t"]) >= 0)
    assert df["t"].iloc[-1] == pytest.approx(10.0)
    # the moment about G is the cross product of the contact force's arm and the force
    stick = df[df["state"] == "rocking-stick"].iloc[5]
    assert abs(stick["moment"]) > 0


def test_presets_overrides_and_options():
    m = rs.preset("nozaki2009", mu0=0.5, impact="housner", pivot="free-flight")
    assert m.mu0 == 0.5 and m.impact == rs.Housner() and m.pivot == "free-flight"
    assert rs.preset("nozaki2009").impact == rs.Ratio(1.0) and rs.preset("nozaki2009").bilateral
    blk = rs.preset("housner-block")
    assert blk.body.I == pytest.approx(18e3 * (0.7**2 + 1.2**2) / 3)
    assert rs.preset("housner-block", I=2e4).body.I == 2e4
    assert rs.preset("housner-block").impact == rs.Housner() and not rs.preset("housner-block").bilateral
    assert rs.preset("nozaki2009", impact="ratio:0.8").impact == rs.Ratio(0.8)


@pytest.mark.parametrize(
    "name, kwargs, param",
    [
        ("nozaki2009", {"M": 0.0}, "M"),
        ("nozaki2009", {"M": -1.0}, "M"),
        ("nozaki2009", {"I": math.nan}, "I"),
        ("nozaki2009", {"I": math.inf}, "I"),
        ("nozaki2009", {"r": 0.0}, "r"),
        ("nozaki2009", {"x0": -0.7}, "x0"),
        ("nozaki2009", {"mu": -0.1}, "mu"),
        ("nozaki2009", {"mu0": -0.1}, "mu0"),
        ("nozaki2009", {"impact": "ratio:1.5"}, "impact"),
        ("nozaki2009", {"impact": "bounce"}, "impact"),
        ("nozaki2009", {"pivot": "glued"}, "pivot"),
        ("housner-block", {"b": 0.0}, "b"),
        ("housner-block", {"h": math.nan}, "h"),
        ("housner-block", {"foo": 1.0}, "parameter"),
        ("nowhere", {}, "preset"),
    ],
)
def test_bad_values_name_the_parameter(name, kwargs, param):
    with pytest.raises(rs.ParameterError) as err:
        rs.preset(name, **kwargs)
    assert err.value.name == param
    assert param in str(err.value) and "expected" in str(err.value)


def test_sites_must_touch_and_lie_below_g():
    ground = Line(0.0, 0.0, 1.0, 0.0)
    body = Body(1.0, 1.0)
    with pytest.raises(rs.ParameterError, match="touches the base"):
        Model(body, (Site("A", Point(0.5, -1.0), ground), Site("B", Point(-0.5, -0.9), ground)), rest=(0.0, 1.0))
    with pytest.raises(rs.ParameterError, match="below G"):
        Model(body, (Site("A", Point(0.5, 1.0), ground), Site("B", Point(-0.5, 1.0), ground)), rest=(0.0, -1.0))
    with pytest.raises(rs.ParameterError, match="eta"):
        rs.Ratio(-0.1)
    with pytest.raises(rs.ParameterError, match="site A"):
        Site("A", Line(0, 0, 1, 0), Line(0, 0, 1, 0))


def test_simulate_rejects_bad_arguments():
    m = rs.preset("housner-block")
    for kwargs, name in [
        ({"duration": -1.0}, "duration"),
        ({"method": "euler"}, "method"),
        ({"method": "rk4", "dt": 0.0}, "dt"),
        ({"rtol": -1e-3}, "rtol"),
        ({"theta0": math.nan}, "theta0"),
    ]:
        with pytest.raises(rs.ParameterError) as err:
            rs.simulate(m, rs.Sine(1.0, 1.0), **kwargs)
        assert err.value.name == name
    with pytest.raises(rs.ParameterError, match="frequency"):
        rs.Sine(1.0, 0.0)
    # a solver's event samples per step size the compiled loop's work arrays
    from rockslide.integrate.solvers import Dop853

    for n_sub in (-1, 65, 2.5):
        wide = type("Wide", (Dop853,), {"n_sub": n_sub})()
        with pytest.raises(rs.ParameterError) as err:
            rs.simulate(m, rs.Sine(1.0, 1.0), 1.0, solver=wide)
        assert err.value.name == "n_sub" and "0 to 64" in str(err.value)
    assert rs.simulate(m, rs.Sine(1.0, 1.0), 1.0, solver=type("Dense", (Dop853,), {"n_sub": 64})()).status == "completed"
    with pytest.raises(rs.ParameterError, match="strictly increasing"):
        rs.Record([0.0, 0.0, 1.0], [0.0, 1.0, 2.0])


def test_record_and_callable_reproduce_the_sine():
    model = rs.preset("nozaki2009", slide=False)
    sine = rs.Sine(11.0, 0.5)
    ref = rs.simulate(model, sine, 1.5)
    t = np.arange(0.0, 1.6, 1e-4)
    rec = rs.Record(t, 11.0 * np.sin(2 * np.pi * 0.5 * t))
    r1 = rs.simulate(model, rec, 1.5)
    r2 = rs.simulate(model, lambda tt: 11.0 * np.sin(2 * np.pi * 0.5 * tt), 1.5)
    assert r1.t_overturn == pytest.approx(ref.t_overturn, abs=1e-6)
    assert r2.t_overturn == pytest.approx(ref.t_overturn, abs=1e-6)
    # a recorded horizontal and vertical motion evaluates as given
    rec2 = rs.Record.uniform(0.5, [0.0, 1.0, 2.0], [0.0, -1.0, -2.0])
    ax, ay = rec2(np.array([0.25, 0.75, 5.0]))
    np.testing.assert_allclose(ax, [0.5, 1.5, 0.0])
    np.testing.assert_allclose(ay, [-0.5, -1.5, 0.0])


def test_augmented_system_is_inspectable():
    m = rs.preset("nozaki2009")
    y = m.rest_state()
    y[4] = 0.5 + math.pi / 2  # s2 of site A at rest
    st = rs.augmented_system(m, y, mode="stick", pivot="A")
    assert st.matrix.shape == (9, 9)  # q'' (3), s'' (2), lam (3), lam_t (1)
    np.testing.assert_allclose(st.matrix @ st.z, st.rhs, atol=1e-6)
    np.testing.assert_allclose(st.matrix[:3, :3], st.M)
    np.testing.assert_allclose(st.matrix[5:8, :3], st.Cq)
    sl = rs.augmented_system(m, y, mode="slip", pivot="A", sigma=1.0)
    assert sl.matrix.shape == (8, 8)
    assert not np.allclose(sl.matrix, sl.matrix.T)  # friction folded in: not symmetric
    # the contact force that the accelerations need (Newton-Euler about G), in the
    # contact frame: its tangential part is mu times its normal part, against the slip
    f_n, f_t, moment_gap = _contact_force_from_motion(m, sl.qdd, aY=0.0)
    assert f_n > 0.0 and f_t == pytest.approx(-m.mu * f_n, rel=1e-9)
    assert moment_gap < 1e-9 * m.body.M * m.g
    # the friction of the same instant enters the solve: rows of q'' balance it
    assert abs(st.lam_t) <= st.lam_n


def _contact_force_from_motion(m, qdd, aY):
    """Site A of nozaki2009 at rest: the contact force that ``M q''`` needs, as ``(f_n, f_t)``
    along the face's normal and tangent, and how far the moment about G is from ``I theta''``."""
    phi, x0, y0 = 0.5, 0.7, 1.2  # the preset's face at A: through (x0, -y0), tangent (cos phi, sin phi)
    t = np.array([math.cos(phi), math.sin(phi)])
    n = np.array([-t[1], t[0]])  # into the body
    M, I, g = m.body.M, m.body.I, m.g
    F = np.array([M * qdd[0], M * qdd[1] + M * (g + aY)])  # M a_G minus gravity and the d'Alembert force
    r = np.array([x0, -y0])  # the contact point from G (s1 = 0, theta = 0)
    moment_gap = abs(I * qdd[2] - (r[0] * F[1] - r[1] * F[0])) / max(1.0, abs(r[0]) + abs(r[1]))
    return float(F @ n), float(F @ t), moment_gap


def test_csv_export(tmp_path):
    res = rs.simulate(rs.preset("housner-block"), rs.Sine(8.0, 1.0), 2.0)
    path = tmp_path / "run.csv"
    res.to_csv(path)
    back = pd.read_csv(path)
    assert len(back) == len(res.t) and list(back.columns)[:4] == ["t", "X", "Y", "theta"]


def test_custom_body_arc_corners_on_ground():
    """Rounded corners (Arc on Line): uplift when a_X exceeds g b'/h', b' and
    h' measured to the arc's ground contact points."""
    ground = Line(0.0, 0.0, 1.0, 0.0)
    rc = 0.05
    sites = (Site("A", Arc(0.65, -1.15, rc), ground), Site("B", Arc(-0.65, -1.15, rc), ground))
    m = Model(Body(18e3, 1.2e4), sites, rest=(0.0, 1.2), impact="housner")
    res = rs.simulate(m, rs.Sine(8.0, 1.0), 1.0)
    up = [e for e in res.events if e.kind == "uplift"][0]
    assert up.t == pytest.approx(math.asin(9.81 * 0.65 / 1.2 / 8.0) / (2 * math.pi), abs=1e-6)
    assert res.summary()["max_constraint_residual"] < 1e-12


def test_paper_moment_option_is_R_f_T_and_close_to_the_exact_moment():
    exc = rs.Sine(11.0, 1.2)
    exact = rs.simulate(rs.preset("nozaki2009"), exc, 10.0)
    paper = rs.simulate(rs.preset("nozaki2009", moment="paper"), exc, 10.0)
    m = np.isfinite(exact.moment)
    np.testing.assert_allclose(np.abs(paper.moment[m]), 1.4 * np.abs(paper.lam_t[m]), rtol=1e-12)
    # the normal force passes near G (MODEL.md section 2): the exact moment is mostly R f_T
    rel = np.sqrt(np.mean((exact.moment[m] - paper.moment[m]) ** 2) / np.mean(exact.moment[m] ** 2))
    assert rel < 0.25
    assert np.corrcoef(exact.moment[m], paper.moment[m])[0, 1] > 0.95
    with pytest.raises(rs.ParameterError, match="moment"):
        rs.preset("nozaki2009", moment="guess")


def test_augmented_system_and_the_integrator_share_one_solve_for_a_pulled_bilateral_pivot():
    from rockslide.integrate.modes import ContactState, ModeChooser

    m = rs.preset("nozaki2009")  # bilateral pivot
    y = m.rest_state()
    y[4] = 0.5 + math.pi / 2  # s2 of site A at rest
    # a base falling faster than g pulls on the pivot
    sl = rs.augmented_system(m, y, mode="slip", pivot="A", aY=-2.0 * 9.81, sigma=1.0)
    assert sl.lam_n < 0.0
    P, S = m.pack()
    exc = rs.Sine(0.0, 1.0, vertical_amplitude=-2.0 * 9.81, vertical_frequency=1e-9, vertical_phase=math.pi / 2)
    chooser = ModeChooser(m, P, S, exc.pack(1.0))
    _, lam = chooser.forces(ContactState.rocking(0, 1.0), y, 0.0)
    assert lam[0, 0] == pytest.approx(sl.lam_n, rel=1e-9)
    assert lam[0, 1] == pytest.approx(sl.lam_t, rel=1e-9)
    # friction of a pulled bilateral pivot follows |lam_n| against the slip: from the motion
    f_n, f_t, moment_gap = _contact_force_from_motion(m, sl.qdd, aY=-2.0 * 9.81)
    assert f_n < 0.0 and f_t == pytest.approx(-m.mu * abs(f_n), rel=1e-9)
    assert moment_gap < 1e-9 * m.body.M * m.g
    np.testing.assert_allclose(sl.matrix @ sl.z, sl.rhs, atol=1e-6 * abs(sl.lam_n))


def test_series_are_made_when_first_read_and_a_result_pickles_before_and_after():
    res = rs.simulate(rs.preset("nozaki2009", slide=True), rs.Sine(11.0, 1.2), 2.0)
    assert "series" not in res.__dict__  # a summary needs none
    before = pickle.loads(pickle.dumps(res))
    assert res.theta.shape == res.t.shape and len(res.t) > 100
    assert "series" in res.__dict__
    after = pickle.loads(pickle.dumps(res))
    for other in (before, after):
        assert other.series.keys() == res.series.keys()
        for name, values in res.series.items():
            np.testing.assert_array_equal(other.series[name], values)
    with pytest.raises(AttributeError):
        _ = res.no_such_series


def test_events_are_made_when_first_read_and_a_result_pickles_before_and_after():
    # the compiled loop's log rows become Event tuples on first reading, equal before and after pickling
    res = rs.simulate(rs.preset("nozaki2009", slide=True), rs.Sine(11.0, 1.2), 3.0)
    assert "events" not in res.__dict__
    before = pickle.loads(pickle.dumps(res))
    events = res.events
    assert "events" in res.__dict__ and res.events is events
    after = pickle.loads(pickle.dumps(res))
    assert before.events == events == after.events
    kinds = [e.kind for e in events]
    assert kinds[:2] == ["uplift", "rocking"] and "impact" in kinds and "slip-onset" in kinds
    impact = events[kinds.index("impact")]
    # an impact's record: the paper's law keeps the rate (eta = 1), the impulse pushes, and
    # the kinetic energy of the stopped slide is lost
    assert impact.omega_after == pytest.approx(impact.omega_before, rel=1e-12) and impact.omega_before != 0.0
    assert impact.impulse[0] > 0.0 and impact.energy_lost > 0.0 and impact.regime in ("stick", "slide")
    assert all(isinstance(e.t, float) for e in events)
    assert [e.t for e in events] == sorted(e.t for e in events)


def test_a_maker_that_fails_inside_is_reported_as_such_not_as_a_missing_attribute():
    def broken():
        return None.rows  # an AttributeError inside the maker

    r = rs.Result("completed", "", 1.0, broken, broken, {})
    for name in ("series", "events"):
        with pytest.raises(RuntimeError, match=f"the {name} could not be made"):
            getattr(r, name)
    with pytest.raises(RuntimeError, match="the series could not be made"):
        _ = r.theta  # a series' name


def test_a_result_made_with_its_series_keeps_them_and_refuses_what_makes_none():
    made = rs.simulate(rs.preset("housner-block"), rs.Sine(11.0, 1.2), 1.0)
    given = rs.Result(made.status, made.message, made.t_end, made.series, made.events, made.stats)
    assert given.series is made.series and given.theta is made.theta
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(given)).theta, made.theta)
    with pytest.raises(TypeError, match="make_series"):
        rs.Result("completed", "", 1.0, 42.0, [], {})
    with pytest.raises(TypeError, match="make_events"):
        rs.Result("completed", "", 1.0, {}, 42.0, {})
    assert rs.Result("completed", "", 1.0, {}, made.events, {}).events is made.events


@pytest.mark.parametrize("before", ["enable", "disable"])
def test_importing_the_package_leaves_the_cyclic_collector_as_it_was(before):
    # the import pauses the collector while it makes its objects, and resumes it only if it ran
    import subprocess
    import sys

    code = f"import gc; gc.{before}(); import rockslide; print(gc.isenabled(), gc.get_freeze_count() == 0)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(before == "enable"), "True"]  # and nothing of the caller's frozen
