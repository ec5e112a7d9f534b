"""Housner's rocking block with scipy ``solve_ivp``: the comparison of ``compare.py``.

A rigid block (mass M, inertia I about G, half-width b, half-height h) on
a base with horizontal acceleration ``a(t) = A sin(2 pi f t)``, corners that
never slide, pivot never lifting off.  With ``R = hypot(b, h)``,
``alpha = atan(b / h)``, ``I_O = I + M R^2`` and ``s = sign(theta)`` (the
pivot: theta > 0 rocks on the corner at -b)::

    I_O theta'' = -s M g R sin(alpha - s theta) + M a R cos(alpha - s theta)

At rest the block lifts off when ``|a| > g tan(alpha)``.  At theta = 0 the
pivot changes with Housner's impact (angular momentum about the new pivot
kept): ``theta'+ = (1 - 2 M R^2 sin^2(alpha) / I_O) theta'-``; an impact that
leaves less than 1e-6 rad/s seats the block.  It overturns when
``|theta| = alpha``.  A plain Python right-hand side, DOP853 and events.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

OMEGA_REST = 1e-6


def simulate(M, I, b, h, g, A, f, duration, rtol=1e-9, atol=1e-12):
    R = math.hypot(b, h)
    alpha = math.atan2(b, h)
    I_O = I + M * R * R
    eta = 1.0 - 2.0 * M * R * R * math.sin(alpha) ** 2 / I_O
    w = 2.0 * math.pi * f

    def acc(t):
        return A * math.sin(w * t)

    t, theta, omega = 0.0, 0.0, 0.0
    side = 0  # 0: seated
    impacts, max_theta, n_steps = [], 0.0, 0
    limit = g * math.tan(alpha)
    while t < duration:
        if side == 0:
            # seated: wait for the base acceleration to reach the uplift limit

            def up(t, y):
                return acc(t) - limit

            def down(t, y):
                return -acc(t) - limit

            up.terminal = down.terminal = True
            up.direction = down.direction = 1
            sol = solve_ivp(lambda t, y: [0.0], (t, duration), [0.0], method="DOP853", events=(up, down),
                            rtol=rtol, atol=atol, max_step=0.05 / f)  # fmt: skip
            n_steps += sol.t.size - 1
            if sol.status != 1:
                break
            if sol.t_events[0].size:
                t, side = float(sol.t_events[0][0]), 1
            else:
                t, side = float(sol.t_events[1][0]), -1
            theta = omega = 0.0
            continue
        s = side

        def rhs(t, y, s=s):
            th, om = y
            return [om, (-s * M * g * R * math.sin(alpha - s * th) + M * acc(t) * R * math.cos(alpha - s * th)) / I_O]

        def impact(t, y, s=s):
            return y[0]

        def overturn(t, y, s=s):
            return s * y[0] - alpha

        def peak(t, y, s=s):
            return y[1]

        impact.terminal = overturn.terminal = True
        impact.direction = -s
        overturn.direction = 1
        sol = solve_ivp(rhs, (t, duration), [theta, omega], method="DOP853", events=(impact, overturn, peak),
                        rtol=rtol, atol=atol, max_step=0.05 / f)  # fmt: skip
        n_steps += sol.t.size - 1
        # the largest tilt is at a turning point (theta' = 0) or at the end
        tilts = np.abs(np.concatenate([sol.y_events[2][:, 0] if sol.y_events[2].size else [], sol.y[0, -1:]]))
        max_theta = max(max_theta, float(np.max(tilts)))
        if sol.status != 1:
            break
        if sol.t_events[1].size:
            return {"impacts": impacts, "max_abs_theta": float(alpha), "overturned": True, "n_steps": n_steps}
        t = float(sol.t_events[0][0])
        omega = eta * float(sol.y_events[0][0][1])
        theta = 0.0
        impacts.append(t)
        side = -s if abs(omega) >= OMEGA_REST else 0
        if side == 0:
            omega = 0.0
    return {"impacts": impacts, "max_abs_theta": max_theta, "overturned": False, "n_steps": n_steps}
