"""The hybrid loop: integrate a mode, locate its first event, switch.

States and switches follow MODEL.md section 4.  The compiled
:func:`~rockslide.integrate.kernel.advance` steps one mode until an event
function changes sign; here the root is located on the dense output, the
event is logged, and the next mode is set up consistently (contact
parameters from the geometry, velocities projected, stick or slip or flight
decided from the contact forces of that instant).
"""

from __future__ import annotations

import math

import numpy as np

from ..contact.friction import slip_direction, sticks
from ..contact.geometry import body_point, closest_contact, material_velocity
from ..dynamics.augmented import accelerations
from ..dynamics.state import FLIGHT, NQ, NY, SEATED, SLIP, STICK
from ..errors import ParameterError, check_finite, check_positive
from ..excitation import as_excitation, exc_eval
from . import kernel as kn
from .events import (
    EV_CONTACT0,
    EV_LAM_N,
    EV_OVERTURN,
    EV_ROCKING,
    EV_SEAT_LIFT,
    EV_SEAT_SLIP,
    EV_SLIP_END,
    EV_SLIP_ONSET,
    EV_UPLIFT0,
    NEV,
    event_values,
    first_event,
)
from .result import Event, Result, build_series
from .solvers import RK4, Dopri5, ExplicitRK

BUF_ROWS = 4096
#: impacts closer together than this many seconds are a Zeno series
ZENO_WINDOW = 1e-6
ZENO_COUNT = 20


class _Run:
    """Mutable state of one run (kept out of the public API)."""

    def __init__(self, model, exc, duration, solver, save_dt, rocking_angle, omega_rest, xtol):
        self.model = model
        self.P, self.S = model.pack(rocking_angle)
        self.exc_pack = exc.pack(duration)
        self.ekind, self.epar, self.etab, exc_step = self.exc_pack
        self.solver = solver
        self.ctl = solver.control(exc_step)
        self.A, self.b, self.c, self.e, self.Pd = solver.tableau()
        self.duration = duration
        self.save_dt = save_dt
        self.omega_rest = omega_rest
        self.xtol = xtol
        self.enabled = np.ones(NEV, dtype=np.bool_)
        if not model.slide:
            self.enabled[EV_SLIP_ONSET] = False
            self.enabled[EV_SEAT_SLIP] = False
        self.events: list[Event] = []
        self.rows: list[np.ndarray] = []
        self.buf = np.zeros((BUF_ROWS, 14))
        self.n_buf = 0
        self.stats = np.zeros(kn.NSTATS)
        self.t_first_negative_lam_n = None
        self.impact_times: list[float] = []
        self.Mdiag = np.array([model.body.M, model.body.M, model.body.I])

    # --- helpers -----------------------------------------------------------
    def site_name(self, k):
        return self.model.sites[k].name

    def acc(self, t):
        return exc_eval(t, self.ekind, self.epar, self.etab)

    def save(self, t, y, mode, pivot, sigma):
        if self.save_dt < 0:
            return
        if self.n_buf >= self.buf.shape[0]:
            self.flush()
        row = self.buf[self.n_buf]
        row[0] = t
        row[1 : 1 + NY] = y
        row[11], row[12], row[13] = mode, pivot, sigma
        self.n_buf += 1

    def flush(self):
        if self.n_buf:
            self.rows.append(self.buf[: self.n_buf].copy())
        self.n_buf = 0

    def forces(self, mode, pivot, sigma, y, t, ydot=None):
        """Contact force ``(lam_n, lam_t)`` of a state; its rates go to ``ydot``."""
        aX, aY = self.acc(t)
        ydot = np.empty(NY) if ydot is None else ydot
        return accelerations(mode, self.S[pivot], sigma, y, aX, aY, self.P, ydot)

    def event_vector(self, mode, pivot, sigma, y, t):
        aX, aY = self.acc(t)
        g = np.empty(NEV)
        event_values(mode, pivot, sigma, y, aX, aY, self.P, self.S, self.enabled, g, np.empty(NY))
        return g

    # --- mode set-up ---------------------------------------------------------
    @staticmethod
    def opened(y):
        """The state with no closed site: the contact parameters lose meaning."""
        y = y.copy()
        y[3:5] = 0.0
        y[NQ + 3 : NQ + 5] = 0.0
        return y

    def close_on(self, k, y, t):
        """Mode of a body that has just closed site k with zero slip velocity.

        Stick if the static cone holds the sticking solution, otherwise slip
        against it (logged as a slip onset); free flight if a unilateral
        pivot would pull.
        """
        y = y.copy()
        gap, s1, s2, _, _ = closest_contact(self.S[k], y[0], y[1], y[2])
        y[3] = s1 if int(self.S[k][0]) != 0 else 0.0
        y[4] = s2
        kn.project(STICK, k, y, self.P, self.S)
        lam_n, lam_t = self.forces(STICK, k, 0.0, y, t)
        if lam_n < 0.0 and not self.model.bilateral:
            return FLIGHT, k, 0.0, self.opened(y)
        if not self.model.slide or sticks(lam_n, lam_t, self.model.mu0):
            return STICK, k, 0.0, y
        self.events.append(Event(t, "slip-onset", self.site_name(k)))
        return SLIP, k, slip_direction(lam_t), y

    def initial(self, theta0, omega0, t0):
        y = self.model.rest_state()
        if theta0 == 0.0 and omega0 == 0.0:
            return SEATED, 0, 0.0, y
        # theta > 0 turns the body counter-clockwise, onto site B (index 1)
        k = 1 if (theta0 > 0.0 or (theta0 == 0.0 and omega0 > 0.0)) else 0
        px, py, _, _ = body_point(self.S[k], y[0], y[1], 0.0, closest_contact(self.S[k], y[0], y[1], 0.0)[1])
        c, s = math.cos(theta0), math.sin(theta0)
        dx, dy = y[0] - px, y[1] - py
        y[0] = px + c * dx - s * dy
        y[1] = py + s * dx + c * dy
        y[2] = theta0
        gap = closest_contact(self.S[k], y[0], y[1], y[2])[0]
        y[1] -= gap
        _, s1, _, _, _ = closest_contact(self.S[k], y[0], y[1], y[2])
        cx, cy, _, _ = body_point(self.S[k], y[0], y[1], y[2], s1)
        y[NQ] = -omega0 * (y[1] - cy)
        y[NQ + 1] = omega0 * (y[0] - cx)
        y[NQ + 2] = omega0
        other = 1 - k
        if closest_contact(self.S[other], y[0], y[1], y[2])[0] < -1e-12:
            raise ParameterError("theta0", theta0, "a tilt that lifts the other site off the base")
        return self.close_on(k, y, t0)

    def impact(self, j, mode, pivot, y, t):
        """Site j closes: apply the impact law, then choose the next mode."""
        S = self.S
        qd = y[NQ : NQ + 3].copy()
        _, s1, s2, nxj, nyj = closest_contact(S[j], y[0], y[1], y[2])
        px, py, _, _ = body_point(S[j], y[0], y[1], y[2], s1)
        r_new = np.array([px - y[0], py - y[1]])
        r_old = None
        rotational = False
        if mode in (STICK, SLIP):
            ox, oy, _, _ = body_point(S[pivot], y[0], y[1], y[2], y[3])
            r_old = np.array([ox - y[0], oy - y[1]])
            d = r_new - r_old
            rotational = qd[2] * (-d[1] * nxj + d[0] * nyj) < 0.0
        qd_after = self.model.impact.apply(qd, r_new, r_old, self.Mdiag, rotational)
        omega_before, omega_after = float(qd[2]), float(qd_after[2])
        self.events.append(Event(t, "impact", self.site_name(j), omega_before, omega_after))
        self.impact_times.append(t)
        y2 = y.copy()
        y2[NQ : NQ + 3] = qd_after
        y2[NQ + 3 : NQ + 5] = 0.0
        # the released (other) site must separate; otherwise both hold
        other = 1 - j
        gap_o, s1o, _, nxo, nyo = closest_contact(S[other], y2[0], y2[1], y2[2])
        vx, vy = material_velocity(S[other], y2[0], y2[1], y2[2], s1o, *qd_after)
        holds = gap_o <= 1e-9 and vx * nxo + vy * nyo < -1e-12
        zeno = abs(omega_after) < self.omega_rest or (
            len(self.impact_times) >= ZENO_COUNT and t - self.impact_times[-ZENO_COUNT] < ZENO_WINDOW
        )
        if holds or zeno:
            y2[NQ:] = 0.0
            y2[3:5] = 0.0
            self.events.append(Event(t, "seated", None))
            return SEATED, 0, 0.0, y2
        return self.close_on(j, y2, t)

    # --- main loop -------------------------------------------------------------
    def run(self, theta0, omega0):
        t = 0.0
        mode, pivot, sigma, y = self.initial(theta0, omega0, t)
        status = "completed"
        message = "The run reached its end time."
        h = self.solver.first_step()
        y0 = np.empty(NY)
        K = np.empty((len(self.b), NY))
        G2 = np.empty((2, NEV))
        tsub = np.empty(4)
        cross = np.zeros(NEV, dtype=np.bool_)
        same_time = 0
        last_switch = -1.0
        self.save(t, y, mode, pivot, sigma)
        last_save = t
        while True:
            g0 = self.event_vector(mode, pivot, sigma, y, t)
            armed = (g0 < 0.0) & self.enabled
            pending = self.immediate(mode, g0)
            if pending is not None and t < self.duration:
                k = pending
                t_e, y_e = t, y.copy()
            else:
                code, t, h, self.n_buf, last_save, jc = kn.advance(
                    y, t, self.duration, h, mode, pivot, sigma, self.enabled, armed,
                    self.P, self.S, self.ekind, self.epar, self.etab,
                    self.A, self.b, self.c, self.e, self.Pd, self.ctl,
                    self.buf, self.n_buf, self.save_dt, last_save, self.stats,
                    y0, K, G2, tsub, cross,
                )  # fmt: skip
                if code == kn.REACHED_END:
                    break
                if code == kn.BUFFER_FULL:
                    self.flush()
                    continue
                if code == kn.STEP_FAILED:
                    status = "failed"
                    message = f"Step size fell below its floor at t = {t:.9g} s in mode {mode}."
                    break
                # EVENT: roots of the crossing events in the bracket
                t0s, hs = tsub[2], tsub[3]
                mask = cross.copy()
                roots = np.full(NEV, np.inf)
                for k in range(NEV):
                    if mask[k]:
                        roots[k] = kn.locate(
                            k, tsub[0], tsub[1], G2[0, k], G2[1, k], t0s, hs, y0, K, self.Pd,
                            mode, pivot, sigma, self.P, self.S, self.ekind, self.epar, self.etab,
                            self.enabled, self.xtol,
                        )  # fmt: skip
                k = first_event(roots, mask)
                t_e = float(roots[k])
                y_e = kn.state_at(t_e, t0s, hs, y0, K, self.Pd, mode, pivot, self.P, self.S)
                t = t_e
            self.save(t_e, y_e, mode, pivot, sigma)
            # guard against switches that never let time advance
            same_time = same_time + 1 if t_e == last_switch else 0
            last_switch = t_e
            if same_time > 50:
                status = "failed"
                message = f"Switches repeat without time advancing at t = {t_e:.9g} s."
                break
            out = self.switch(k, mode, pivot, sigma, y_e, t_e)
            if out is None:
                status = "overturned"
                message = f"The body overturned at t = {t_e:.6f} s."
                break
            mode, pivot, sigma, y = out
            y = np.ascontiguousarray(y, dtype=float)
            self.save(t_e, y, mode, pivot, sigma)
            last_save = t_e
            if self.solver.adaptive:
                h = self.restart_step(mode, pivot, sigma, y, t_e)
        self.flush()
        return status, message, t

    def restart_step(self, mode, pivot, sigma, y, t):
        """First step after a switch, short enough to see the next one.

        After an impact the released site comes down again within about
        ``2 |theta'| / |theta''|``: the first step takes a quarter of it, so
        that the sign test sees the gap open before it closes.
        """
        h = self.solver.first_step()
        if mode in (STICK, SLIP):
            yd = np.empty(NY)
            self.forces(mode, pivot, sigma, y, t, yd)
            w, a = abs(y[NQ + 2]), abs(yd[NQ + 2])
            if w > 0.0 and a > 0.0:
                h = min(h, max(0.25 * w / a, 1e-12))
        return h

    def immediate(self, mode, g0):
        """An event whose condition already holds when a mode starts."""
        if mode == SEATED:
            for k in (EV_SEAT_LIFT, EV_UPLIFT0, EV_UPLIFT0 + 1, EV_SEAT_SLIP):
                if self.enabled[k] and g0[k] > 0.0:
                    return k
        return None

    def switch(self, k, mode, pivot, sigma, y, t):
        """Next ``(mode, pivot, sigma, y)`` after event k; ``None`` if overturned."""
        if k == EV_OVERTURN:
            site = self.site_name(pivot) if mode in (STICK, SLIP) else None
            self.events.append(Event(t, "overturn", site))
            return None
        if k == EV_ROCKING:
            self.events.append(Event(t, "rocking", self.site_name(pivot) if mode in (STICK, SLIP) else None))
            self.enabled[EV_ROCKING] = False
            return mode, pivot, sigma, y
        if k == EV_SEAT_SLIP:
            # sliding on both sites is not a state of this model: say when it would start
            self.events.append(Event(t, "seated-slip-limit", None))
            self.enabled[EV_SEAT_SLIP] = False
            return mode, pivot, sigma, y
        if k == EV_LAM_N:
            if self.t_first_negative_lam_n is None:
                self.t_first_negative_lam_n = t
            if self.model.bilateral:
                self.events.append(Event(t, "lam_n-negative", self.site_name(pivot)))
                self.enabled[EV_LAM_N] = False
                return mode, pivot, sigma, y
            self.events.append(Event(t, "lift-off", self.site_name(pivot)))
            return FLIGHT, pivot, 0.0, self.opened(y)
        if k in (EV_UPLIFT0, EV_UPLIFT0 + 1):
            j = k - EV_UPLIFT0
            self.events.append(Event(t, "uplift", self.site_name(j)))
            return self.close_on(j, y, t)
        if k == EV_SEAT_LIFT:
            self.events.append(Event(t, "lift-off", None))
            return FLIGHT, 0, 0.0, y
        if k == EV_SLIP_ONSET:
            lam_n, lam_t = self.forces(STICK, pivot, 0.0, y, t)
            self.events.append(Event(t, "slip-onset", self.site_name(pivot)))
            return SLIP, pivot, slip_direction(lam_t), y
        if k == EV_SLIP_END:
            self.events.append(Event(t, "slip-end", self.site_name(pivot)))
            return self.close_on(pivot, y, t)
        j = k - EV_CONTACT0
        return self.impact(j, mode, pivot, y, t)


def _solver_from(method, rtol, dt, solver) -> ExplicitRK:
    if solver is not None:
        if not isinstance(solver, ExplicitRK):
            raise ParameterError("solver", repr(solver), "an ExplicitRK solver such as Dopri5() or RK4()")
        return solver
    if method == "adaptive":
        if dt is not None:
            raise ParameterError("dt", dt, "no fixed step with method='adaptive' (use rtol)")
        return Dopri5() if rtol is None else Dopri5(rtol=check_positive("rtol", rtol))
    if method == "rk4":
        return RK4() if dt is None else RK4(dt=check_positive("dt", dt))
    raise ParameterError("method", method, "'adaptive' or 'rk4'")


def simulate(
    model,
    excitation,
    duration: float = 10.0,
    *,
    method: str = "adaptive",
    rtol: float | None = None,
    dt: float | None = None,
    solver: ExplicitRK | None = None,
    theta0: float = 0.0,
    omega0: float = 0.0,
    save_dt: float | None = None,
    rocking_angle: float = 0.01,
    omega_rest: float = 1e-6,
    xtol: float = 1e-12,
) -> Result:
    """Simulate the body on its shaking base for ``duration`` seconds.

    ``method``: ``"adaptive"`` (Dormand-Prince 5(4), default) or ``"rk4"``
    (fixed step ``dt``, default 1e-6 s), or pass a ``solver`` object.
    ``theta0``/``omega0``: initial tilt (rad) and rate (rad/s) for free
    rocking.  ``save_dt``: spacing of saved states (0: every step, negative:
    none but events; default 0 for adaptive and 1e-4 s for fixed steps).
    ``rocking_angle``: |theta| that counts as rocking (paper: 0.01 rad);
    ``omega_rest``: impacts leaving less angular velocity seat the body.
    ``xtol``: time tolerance of event location (s).
    """
    duration = check_positive("duration", duration)
    exc = as_excitation(excitation)
    theta0 = check_finite("theta0", theta0)
    omega0 = check_finite("omega0", omega0)
    check_positive("rocking_angle", rocking_angle)
    check_positive("xtol", xtol)
    solver = _solver_from(method, rtol, dt, solver)
    if save_dt is None:
        save_dt = 0.0 if solver.adaptive else 1e-4
    save_dt = float(save_dt)
    run = _Run(model, exc, duration, solver, save_dt, rocking_angle, omega_rest, xtol)
    status, message, t_end = run.run(theta0, omega0)
    rows = np.vstack(run.rows) if run.rows else np.zeros((0, 14))
    series = build_series(rows, model, run.P, run.S, run.exc_pack)
    st = run.stats
    stats = {
        "max_abs_theta": st[kn.ST_MAX_THETA],
        "t_max_abs_theta": st[kn.ST_T_MAX_THETA],
        "slip_distance": st[kn.ST_SLIP_DIST],
        "max_constraint_residual": st[kn.ST_RESIDUAL],
        "n_steps": st[kn.ST_STEPS],
        "n_rejected": st[kn.ST_REJECTED],
        "t_first_negative_lam_n": run.t_first_negative_lam_n,
    }
    return Result(status, message, t_end, series, run.events, stats, model, exc, solver)
