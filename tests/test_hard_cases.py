"""Numerically hard cases: each ends in a defined state with a message.

Never a hang, never a silently wrong answer: impacts accumulating in
finite time, a base falling faster than gravity, a discontinuous
excitation, stick and slip limits equal, an excitation too fast for the
model, a tilted start on a curved contact.
"""

import numpy as np
import pytest

import rockslide as rs
from rockslide.sweep.spectrum import rocking_parameters


def test_impacts_accumulating_in_finite_time_end_seated():
    # Newton restitution 0.5: each rocking impact halves the approach; the impact
    # times accumulate (a Zeno series) and the block comes to rest on both sites
    block = rs.preset("housner-block", impact="newton:0.5")
    res = rs.simulate(block, rs.Sine(0.0, 1.0), 4.0, theta0=0.2)
    assert res.status == "completed"
    n = sum(e.kind == "impact" for e in res.events)
    assert 3 <= n < 500
    assert res.series["state"][-1] == "seated"
    assert abs(res.series["theta"][-1]) < 1e-9 and abs(res.series["thetad"][-1]) < 1e-9
    assert res.stats["n_steps"] < 20_000


@pytest.mark.parametrize("pivot", ["free-flight", None])
def test_a_base_falling_faster_than_gravity_throws_the_body_into_flight(pivot):
    t = np.linspace(0.0, 5.0, 501)
    falling = rs.Record(t, 0.0 * t, -20.0 + 0.0 * t)  # a_Y = -20 m/s^2 < -g
    model = rs.preset("housner-block") if pivot is None else rs.preset("nozaki2009", pivot=pivot)
    res = rs.simulate(model, falling, 2.0)
    # it floats up from the base, untilted: flight to the end, never "overturned"
    assert res.status == "completed", res.message
    assert [e.kind for e in res.events] == ["lift-off"] and res.events[0].t == 0.0
    assert res.summary()["max_abs_theta"] == 0.0
    # relative to the base it rises at 20 - g: Y(t) = Y0 + (20 - g) t^2 / 2
    s = res.series
    assert s["Y"][-1] - s["Y"][0] == pytest.approx(0.5 * (20.0 - model.g) * 2.0**2, rel=1e-9)


def test_a_discontinuous_excitation_is_stepped_across_its_jumps():
    block = rs.preset("housner-block")
    alpha = rocking_parameters(block)[1]
    # a rectangular pulse above the uplift level g tan(alpha): rocking starts at t = 0
    res = rs.simulate(block, rs.Pulse("rectangular", 1.5 * block.g * np.tan(alpha), duration=0.3), 3.0)
    assert res.status in ("completed", "overturned")
    assert res.events[0].kind == "uplift" and res.events[0].t == pytest.approx(0.0, abs=1e-12)
    assert res.stats["max_constraint_residual"] < 1e-10


def test_stick_and_slip_limits_equal_switch_cleanly():
    model = rs.preset("nozaki2009", mu=0.4, mu0=0.4)
    res = rs.simulate(model, rs.Sine(11.0, 1.2), 10.0)
    assert res.status in ("completed", "overturned"), res.message
    assert res.stats["energy_residual"] < 1e-6


def test_an_excitation_too_fast_for_the_model_fails_with_its_energy_balance():
    # 2 kHz: thousands of micro-impacts the steps cannot resolve; the energy balance says so
    res = rs.simulate(rs.preset("nozaki2009"), rs.Sine(11.0, 2e3), 1.0, save_dt=-1)
    if res.status == "failed":
        assert "energy balance" in res.message or "below the base" in res.message
    else:
        assert res.stats["energy_residual"] < 1e-3


def test_a_tilted_start_on_a_curved_contact_touches_exactly():
    # lines on arcs: the contact point moves as the body is tilted onto one site
    model = rs.preset("nozaki2009", slide=False, impact="housner", pivot="free-flight", phi=0.3)
    alpha = rocking_parameters(model)[1]
    for theta0 in (0.5 * alpha, -0.5 * alpha, 0.2 * alpha):
        res = rs.simulate(model, rs.Sine(0.0, 1.0), 1.0, theta0=theta0)
        assert res.status == "completed", res.message
        assert res.stats["max_penetration"] < 1e-12


def test_a_finely_sampled_smooth_function_is_stepped_as_smooth():
    # sampled every 1e-6 s: 3e6 kinks of the interpolant, artefacts of the sampling;
    # the steps follow the function (a few hundred), and the result is the sine's
    model = rs.preset("nozaki2009", slide=False)
    ref = rs.simulate(model, rs.Sine(11.0, 0.5), 3.0)
    res = rs.simulate(model, rs.Callable(lambda t: 11.0 * np.sin(np.pi * t), dt=1e-6), 3.0)
    assert res.status == ref.status == "overturned"
    assert res.t_overturn == pytest.approx(ref.t_overturn, abs=1e-9)
    assert res.stats["n_steps"] < 5 * ref.stats["n_steps"]
    packed = rs.Callable(lambda t: 11.0 * np.sin(np.pi * t), dt=1e-6).pack(3.0)
    assert packed.breaks.size == 0 and packed.max_step == pytest.approx(1.0 / 8.0, rel=1e-3)  # 1/16 of the period


def test_a_sampled_function_keeps_its_real_jumps():
    pulse = rs.Callable(lambda t: np.where(t < 0.3, 15.0, 0.0), dt=1e-4)
    packed = pulse.pack(3.0)
    # the jump lies between two samples: both ends of that interval are kinks, no other sample
    np.testing.assert_allclose(packed.breaks, [0.2999, 0.3], atol=1e-12)
    block = rs.preset("housner-block")
    a, b = rs.simulate(block, pulse, 3.0), rs.simulate(block, rs.Pulse("rectangular", 15.0, duration=0.3), 3.0)
    assert a.status == b.status
    assert [e.kind for e in a.events[:2]] == [e.kind for e in b.events[:2]]
    assert a.events[1].t == pytest.approx(b.events[1].t, abs=1e-9)


def test_a_grazing_uplift_event_is_a_defined_outcome():
    # the excitation's peak exactly at the uplift level g b / h: the uplift moment touches
    # zero at the peak without crossing (a double root of the event function)
    block = rs.preset("housner-block", mu0=2.0, mu=2.0)
    level = block.g * 0.7 / 1.2
    at = rs.simulate(block, rs.Sine(level, 1.0, phase=0.0), 3.0)
    below = rs.simulate(block, rs.Sine(level * (1 - 1e-9), 1.0), 3.0)
    above = rs.simulate(block, rs.Sine(level * (1 + 1e-4), 1.0), 3.0)
    for res in (at, below, above):
        assert res.status == "completed", res.message
        assert res.stats["max_constraint_residual"] < 1e-10
    assert not any(e.kind == "uplift" for e in below.events)
    assert at.summary()["max_abs_theta"] < 1e-9  # at most a lift of round-off size
    assert any(e.kind == "uplift" for e in above.events)


def test_sliding_and_uplift_at_the_same_level_end_defined():
    # mu0 = b/h: the seated block would start to slide and to rock at the same base
    # acceleration: it lifts and slips at one instant (rocking-slip), slides on both
    # sites later, and each of these switches meets the other's limit
    block = rs.preset("housner-block", mu0=0.7 / 1.2, mu=0.7 / 1.2)
    for A in (block.g * 0.7 / 1.2 * 1.02, 9.0, 12.0):
        res = rs.simulate(block, rs.Sine(A, 1.0), 4.0)
        assert res.status in ("completed", "overturned"), (A, res.message)
        assert res.stats["max_constraint_residual"] < 1e-8
        assert res.stats["energy_residual"] < 1e-6
        kinds = {e.kind for e in res.events}
        assert kinds & {"sliding", "uplift", "slip-onset"}, (A, kinds)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_nanosecond_spike_leaves_the_body_seated(engine):
    # 20 m/s^2 for about a nanosecond: the body lifts by some 1e-17 rad and comes back.
    # The lifted site touched without approaching; its gap is round-off, so its event is
    # its approach: it closes again (a plastic impact) instead of sinking into the base
    spike = rs.Record(np.array([0.0, 1e-9, 2e-9, 2.0]), np.array([0.0, 20.0, 0.0, 0.0]))
    res = rs.simulate(rs.preset("nozaki2009"), spike, 2.0, engine=engine)
    assert res.status == "completed", res.message
    assert [e.kind for e in res.events] == ["uplift", "impact", "seated"]
    assert res.events[1].t < 1e-8
    assert res.summary()["max_abs_theta"] < 1e-15
    assert res.series["state"][-1] == "seated"


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_chatter_of_sliding_impacts_ends_seated_not_below_the_base(engine):
    # low friction and Newton restitution: the released block chatters on both sites
    # (impacts, slip onsets and slip ends within microseconds) and comes to rest
    block = rs.preset("rounded-block", mu0=0.2276, mu=0.1995, b=0.6305, h=1.0924, impact="newton:0.2")
    res = rs.simulate(block, rs.Sine(0.0, 1.0), 3.0, theta0=0.35176, omega0=-0.39361, engine=engine)
    assert res.status == "completed", res.message
    assert res.stats["max_penetration"] < 1e-9
    assert res.series["state"][-1] == "seated"


def test_an_overturned_start_is_asked_for_or_refused():
    block = rs.preset("housner-block")
    alpha = rocking_parameters(block)[1]
    with pytest.raises(rs.ParameterError, match="overturned_start"):
        rs.simulate(block, rs.Sine(0.0, 1.0), 1.0, theta0=1.1 * alpha)
    res = rs.simulate(block, rs.Sine(0.0, 1.0), 1.0, theta0=1.1 * alpha, overturned_start=True)
    assert res.status == "overturned" and res.t_overturn == 0.0 and res.t_end == 0.0
    assert [(e.kind, e.site) for e in res.events] == [("overturn", "B")]
    # inside the tipping angle the option changes nothing
    a = rs.simulate(block, rs.Sine(0.0, 1.0), 1.0, theta0=0.5 * alpha)
    b = rs.simulate(block, rs.Sine(0.0, 1.0), 1.0, theta0=0.5 * alpha, overturned_start=True)
    assert [e.t for e in a.events] == [e.t for e in b.events]


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_pivot_pulling_from_the_first_instant_is_reported(engine):
    # the paper's bilateral pivot under a base falling at 20 m/s^2 > g: the pivot pulls at once
    t = np.linspace(0.0, 5.0, 501)
    res = rs.simulate(rs.preset("nozaki2009"), rs.Record(t, 0.0 * t, -20.0 + 0.0 * t), 2.0, engine=engine)
    assert res.summary()["t_first_negative_lam_n"] == 0.0
    assert np.nanmin(res.series["lam_n"][res.series["t"] < 0.05]) < 0.0  # the saved forces say so too
