"""Ground motions: record files, units, scaling, pulses, and records as breakpoints."""

import math
from pathlib import Path

import numpy as np
import pytest

import rockslide as rs
from rockslide.cli import main
from rockslide.io.records import G_STANDARD, write_at2

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "records"


def test_at2_round_trip_and_the_older_header(tmp_path):
    a = 0.2 * np.sin(np.linspace(0.0, 6.0, 101))
    write_at2(tmp_path / "a.AT2", a, 0.02)
    rec = rs.Record.read(tmp_path / "a.AT2")
    np.testing.assert_allclose(rec.ax, a * G_STANDARD, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(rec.t, 0.02 * np.arange(101))
    assert rec.name == "a.AT2"
    old = tmp_path / "old.at2"
    old.write_text("title\nsite\nunits g\n   4    0.0050   NPTS, DT\n0.1 0.2\n-0.1 0.0\n")
    rec = rs.Record.read(old)
    np.testing.assert_allclose(rec.ax, np.array([0.1, 0.2, -0.1, 0.0]) * G_STANDARD)
    assert rec.duration == pytest.approx(0.015)


def test_two_column_one_column_and_units(tmp_path):
    p = tmp_path / "rec.csv"
    p.write_text("time,acc\n0.0,0.0\n0.5,100.0\n1.0,-50.0\n")
    rec = rs.Record.read(p, units="cm/s2")
    np.testing.assert_allclose(rec.ax, [0.0, 1.0, -0.5])
    q = tmp_path / "one.txt"
    q.write_text("# accelerations in g\n0.1\n0.2 0.3\n")
    rec = rs.Record.read(q, dt=0.01, units="g")
    np.testing.assert_allclose(rec.t, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(rec.ax, np.array([0.1, 0.2, 0.3]) * G_STANDARD)
    with pytest.raises(rs.ParameterError, match="units"):
        rs.Record.read(p, units="furlongs")


@pytest.mark.parametrize(
    "text, where",
    [
        ("PEER\nx\ny\nNPTS= 10, DT= 0.01 SEC\n1 2 3\n", "NPTS = 10"),
        ("PEER\nx\ny\nno counts here\n1 2 3\n", "line 4"),
        ("PEER\nx\ny\nNPTS= 3, DT= 0.01 SEC\n1 2 abc\n", "line 5"),
        ("", "empty"),
    ],
)
def test_malformed_at2_files_name_the_file_and_line(tmp_path, text, where):
    p = tmp_path / "bad.AT2"
    p.write_text(text)
    with pytest.raises(rs.ParameterError) as err:
        rs.Record.read(p)
    assert "bad.AT2" in str(err.value) and where in str(err.value)


def test_malformed_two_column_and_missing_dt(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("0 0\n0.1 1 2\n")
    with pytest.raises(rs.ParameterError, match="line 2"):
        rs.Record.read(p)
    p.write_text("0 0\n0.2 1\n0.1 2\n")
    with pytest.raises(rs.ParameterError, match="increasing"):
        rs.Record.read(p)
    with pytest.raises(rs.ParameterError, match="sample spacing"):
        rs.Record.read(p, fmt="one-column")


def test_scaling_peaks_and_the_vertical_component(tmp_path):
    A, f = 2.0, 1.0
    t = np.linspace(0.0, 1.0, 2001)
    rec = rs.Record(t, A * np.sin(2 * np.pi * f * t))
    assert rec.pga == pytest.approx(A, rel=1e-6)
    # v = A/w (1 - cos w t): peak 2 A / w
    assert rec.pgv == pytest.approx(2 * A / (2 * np.pi * f), rel=1e-5)
    assert rec.scaled(pga=5.0).pga == pytest.approx(5.0)
    assert rec.scaled(0.5).pga == pytest.approx(1.0, rel=1e-6)
    with pytest.raises(rs.ParameterError, match="exactly one"):
        rec.scaled(2.0, pga=1.0)
    h = tmp_path / "h.txt"
    v = tmp_path / "v.txt"
    h.write_text("0 1\n1 1\n2 1\n")
    v.write_text("0 0\n2 4\n")
    both = rs.Record.read(h, vertical=v)
    np.testing.assert_allclose(both.ay, [0.0, 2.0, 4.0])


def test_baseline_correction_removes_the_velocity_drift():
    t = np.linspace(0.0, 10.0, 5001)
    a = np.sin(2 * np.pi * t) + 0.05  # an offset: the velocity drifts by 0.05 t
    rec = rs.Record(t, a).baseline_corrected(1)
    v = np.concatenate([[0.0], np.cumsum(0.5 * (rec.ax[1:] + rec.ax[:-1]) * np.diff(t))])
    assert abs(np.polyfit(t, v, 1)[0]) < 1e-9
    assert np.max(np.abs(rec.ax - np.sin(2 * np.pi * t))) < 1e-3


def test_pulses_against_hand_values():
    A, f = 3.0, 2.0
    T = 1.0 / f
    sine = rs.Pulse("one-sine", A, f, n=2)
    ax, _ = sine(np.array([T / 4, 3 * T / 4, 1.75 * T, 2.01 * T]))
    np.testing.assert_allclose(ax, [A, -A, -A, 0.0], atol=1e-12)
    cos = rs.Pulse("cycloidal-b", A, f)
    np.testing.assert_allclose(cos(np.array([0.0, T / 2, 1.01 * T]))[0], [A, -A, 0.0], atol=1e-12)
    rect = rs.Pulse("rectangular", A, duration=0.3)
    np.testing.assert_allclose(rect(np.array([0.1, 0.29, 0.31]))[0], [A, A, 0.0])
    ricker = rs.Pulse("ricker", A, f)
    t0 = 1.5 / f
    tau = 1.0 / (math.sqrt(2.0) * math.pi * f)  # zero crossings at pi f (t - t0) = +-1/sqrt(2)
    np.testing.assert_allclose(ricker(np.array([t0, t0 + tau, t0 - tau]))[0], [A, 0.0, 0.0], atol=1e-12)
    with pytest.raises(rs.ParameterError, match="pulse"):
        rs.Pulse("triangle", 1.0, 1.0)


def test_cycloidal_c_pulse_ends_with_the_ground_at_rest_where_it_started():
    for n, phi_over_pi in ((1, 0.0697), (2, 0.0410)):
        p = rs.Pulse("cycloidal-c", 1.0, 1.0, n=n)
        t = np.linspace(0.0, p.length, 200001)
        a = p(t)[0]
        v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
        d = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        assert abs(v[-1]) < 1e-9 and abs(d[-1]) < 1e-9
        phi = rs.excitation.cycloidal_c_phase(n)
        assert phi / math.pi == pytest.approx(phi_over_pi, abs=1e-4)


def test_a_pathological_record_costs_about_what_a_uniform_one_does():
    rng = np.random.default_rng(7)
    t_u = np.linspace(0.0, 10.0, 2001)
    t_x = np.unique(np.concatenate([t_u, rng.uniform(0.0, 10.0, 400), [3.0 + 1e-9, 3.0 + 2e-9, 6.0 + 1e-10]]))
    f = lambda t: 4.0 * np.sin(2 * np.pi * t)  # noqa: E731
    model = rs.preset("housner-block", mu=0.3, mu0=0.3)
    ru = rs.simulate(model, rs.Record(t_u, f(t_u)), 10.0, save_dt=-1.0)
    rx = rs.simulate(model, rs.Record(t_x, f(t_x)), 10.0, save_dt=-1.0)
    assert ru.status == rx.status == "completed"
    # one step per sample interval at most, plus what the motion needs
    assert rx.summary()["n_steps"] <= ru.summary()["n_steps"] + (t_x.size - t_u.size) + 50
    assert rx.summary()["slip_distance"] == pytest.approx(ru.summary()["slip_distance"], rel=1e-3)


def test_a_pulse_end_is_a_breakpoint():
    """A rectangular pulse: the sliding block's velocity at the pulse end is (A - mu g) t_p exactly."""
    A, tp, mu = 6.0, 0.4, 0.3
    model = rs.preset("housner-block", b=1.0, h=0.5, mu=mu, mu0=mu)
    res = rs.simulate(model, rs.Pulse("rectangular", A, duration=tp), 1.0)
    s = res.series
    i = np.argmin(np.abs(s["t"] - tp))
    assert s["t"][i] == pytest.approx(tp, abs=1e-12)
    assert s["Xd"][i] == pytest.approx(-(A - mu * 9.81) * tp, rel=1e-9)


def test_shipped_synthetic_records():
    files = sorted(EXAMPLES.glob("*.AT2"))
    assert len(files) == 3
    for p in files:
        rec = rs.Record.read(p)
        assert rec.duration >= 10.0
        assert 0.2 * G_STANDARD < rec.pga < 0.4 * G_STANDARD
        res = rs.simulate(rs.preset("housner-block", b=0.25, h=1.0), rec.scaled(pga=4.0), rec.duration + 2.0, save_dt=-1.0)
        assert res.status in ("completed", "overturned") and res.summary()["max_penetration"] < 1e-9


def test_cli_record_and_pulse(tmp_path, capsys):
    rec = EXAMPLES / "synthetic-rock.AT2"
    assert main(["simulate", "--preset", "housner-block", "--record", str(rec), "--pga", "3.0", "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["t_end"] == pytest.approx(rs.Record.read(rec).t[-1] + 5.0)
    assert main(["simulate", "--preset", "housner-block", "--pulse", "one-sine", "--amplitude", "8", "--frequency", "2",
                 "--duration", "3", "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    bad = tmp_path / "bad.AT2"
    bad.write_text("PEER\nx\ny\nNPTS= 10, DT= 0.01\n1 2\n")
    assert main(["simulate", "--record", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.AT2" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert main(["simulate", "--scale", "2"]) == 2
    assert "only with --record" in capsys.readouterr().err


def test_uniform_record_index_equals_the_bisection():
    """A uniformly sampled record finds its interval by the index (par[0] = 1/dt): the same values as the bisection."""
    from rockslide.excitation import exc_eval

    rng = np.random.default_rng(7)
    rec = rs.Record.uniform(0.005, rng.normal(size=2001), rng.normal(size=2001), t0=0.3)
    kind, par, tab, _, breaks = rec.pack(10.0)
    assert par[0] == pytest.approx(200.0)
    ts = np.concatenate([breaks, breaks + 1e-15, breaks - 1e-15, rng.uniform(0.0, 11.0, 5000), [tab[0, -1]]])
    for t in ts:
        assert exc_eval(t, kind, par, tab) == exc_eval(t, kind, np.zeros(6), tab)
    # irregular samples keep the bisection
    t_irr = np.cumsum(rng.uniform(0.001, 0.01, 500))
    assert rs.Record(t_irr, rng.normal(size=500)).pack(5.0).par[0] == 0.0
