"""Closed-form reference results for a uniform rectangular rigid block.

Pure functions (Python + NumPy only); they do not use the simulator.

Conventions (shared by every function)
--------------------------------------
* Block: half-width ``b``, half-height ``h``, mass ``M``, centroidal inertia
  ``I = M (b**2 + h**2) / 3``, ``R = sqrt(b**2 + h**2)``, ``alpha = atan(b/h)``,
  slenderness ratio ``beta = b/h``.  The pivot inertia is
  ``I_O = I + M R**2 = 4 M R**2 / 3``.
* Ground: the line ``Y = 0`` of the base frame, which moves with the ground.
  X right, Y up.  In the base frame the body feels gravity ``-M g`` and the
  d'Alembert force ``-M a_b`` at G (``a_b = (a_X, a_Y)`` is the ground
  acceleration).
* Corners in the body frame: ``A = (+b, -h)`` (right), ``B = (-b, -h)``
  (left).  ``theta`` is counter-clockwise positive; ``theta > 0`` lifts A, so
  the body pivots on B.
* Coulomb friction: ``mu0`` (static) decides whether a site sticks
  (``|F_t| <= mu0 F_n``); a sliding site carries ``|F_t| = mu F_n`` against its
  slip (``mu`` dynamic, ``mu <= mu0``).

With the seated block at ``theta = 0`` and a contact force ``(F_t, N)`` at a
corner offset ``(dx, dy)`` from G, the moment about G is ``dx N - dy F_t``;
the corner accelerations for zero angular velocity are
``(Xdd + h thdd, Ydd + dx thdd)`` (``dy = -h`` for both corners).

A constant vertical ground acceleration ``a_Y > -g`` only replaces ``g`` by
``g + a_Y`` in every result of items 1-4 below (gravity and the vertical
d'Alembert force add at G).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "MODES",
    "rock_stick_limit",
    "rock_friction_required",
    "slide_rock_friction_limit",
    "initiation_mode",
    "initiation_boundaries",
    "initiation_intervals",
    "newmark_rectangular_pulse",
    "corner_impact_stick_threshold",
    "corner_impact",
    "uplift_time_sine",
    "flight_time_free_fall",
]

MODES = ("rest", "slide", "rock", "slide-rock")


def _check_block(b, h):
    if not (b > 0 and h > 0):
        raise ValueError("b and h must be positive")


def _check_friction(mu0, mu):
    if not (mu >= 0 and mu0 >= mu):
        raise ValueError("need 0 <= mu <= mu0")


# ---------------------------------------------------------------------------
# 1. initiation of motion from rest (constant horizontal ground acceleration)
# ---------------------------------------------------------------------------


def rock_stick_limit(mu0, beta):
    """Largest ``a/g`` for which rocking on the trailing corner can stick.

    From the rock-in-stick solution (see :func:`initiation_mode`)::

        F_t / N = (r (1 + 4 beta^2) + 3 beta) / (4 + beta^2 + 3 beta r) <= mu0
        <=>  r (1 + 4 beta^2 - 3 beta mu0) <= mu0 (4 + beta^2) - 3 beta

    so ``r_rock = (mu0 (4 + beta^2) - 3 beta) / (1 + 4 beta^2 - 3 beta mu0)``
    when the bracket on the left is positive, and ``inf`` (sticks for every
    ``r``) when ``mu0 >= (1 + 4 beta^2) / (3 beta)`` (then the right-hand side
    is ``>= 4 (1 + beta^2)^2 / (3 beta) > 0``).  ``r_rock`` increases with
    ``mu0`` and ``r_rock(mu0 = beta) = beta``.  The same expression with
    ``mu`` in place of ``mu0`` is the lower limit of slide-rock.  Shenton
    (1996), J. Eng. Mech. 122(7), rock / slide-rock separatrix.
    """
    d = 1.0 + 4.0 * beta**2 - 3.0 * beta * mu0
    if d <= 0.0:
        return math.inf
    return (mu0 * (4.0 + beta**2) - 3.0 * beta) / d


def rock_friction_required(a_over_g, beta):
    """Static friction needed at the pivot for the rock mode to start.

    ``mu_req(r) = (r (1 + 4 beta^2) + 3 beta) / (4 + beta^2 + 3 beta r)``,
    the ratio ``F_t/N`` at the pivot of the rock-in-stick solution at
    ``theta = 0``; it equals ``beta`` at ``r = beta`` and rises towards
    ``(1 + 4 beta^2)/(3 beta)`` as ``r -> inf`` ("the friction required to
    initiate a rock mode increases with ground acceleration", Shenton 1996).
    """
    r = abs(a_over_g)
    return (r * (1.0 + 4.0 * beta**2) + 3.0 * beta) / (4.0 + beta**2 + 3.0 * beta * r)


def slide_rock_friction_limit(beta):
    """``(1 + 4 beta^2) / (3 beta)``: above it slide-rock has ``N < 0``.

    In slide-rock the pivot normal force is
    ``N = M g (1 + beta^2) / (1 + 4 beta^2 - 3 mu beta)``; it is positive only
    for ``mu`` below this value (beyond it the sliding hypothesis is a
    Painleve-type inconsistency, and rock-in-stick is consistent for every
    ``a``, see :func:`rock_stick_limit`).
    """
    return (1.0 + 4.0 * beta**2) / (3.0 * beta)


def initiation_mode(a_over_g, mu0, mu, b, h):
    """Mode that starts from rest under a step ``a_X = a_over_g * g`` at t = 0.

    Flat rigid ground, no vertical excitation, theta = 0, zero velocities.
    Write ``r = |a|/g``, ``beta = b/h``.  For ``a > 0`` the d'Alembert force
    ``-M a`` points left: the body tends to slip left and to pivot on the
    left corner B (for ``a < 0`` everything is mirrored: pivot A, slip right;
    the returned mode is the same).  Newton-Euler at theta = 0::

        M Xdd = -M a + F_A + F_B,   M Ydd = -M g + N_A + N_B,
        I thdd = b (N_A - N_B) + h (F_A + F_B)

    * rest (both corners stick, all accelerations zero):
      ``N_A = M (g - a h/b)/2 >= 0`` and ``|F_A + F_B| = M a <= mu0 M g``
      -> ``r <= min(mu0, beta)``.
    * slide (both corners slide left, ``F = +mu N``, thdd = 0):
      ``Xdd = g (mu - r) < 0`` needs ``r > mu``; the moment gives
      ``N_A = M g (1 - mu/beta)/2 >= 0`` -> ``mu <= beta`` (independent of a).
    * rock (stick on B, A open): B fixed gives ``Xdd = -h thdd``,
      ``Ydd = b thdd`` and ``I_O thdd = M (h a - b g)``, i.e.
      ``thdd = 3 g (r - beta) / (4 h (1 + beta^2))``;
      A's gap acceleration ``2 b thdd >= 0`` -> ``r >= beta``;
      ``N_B = M g (4 + beta^2 + 3 beta r) / (4 (1 + beta^2)) > 0``,
      ``F_B = M g (r (1 + 4 beta^2) + 3 beta) / (4 (1 + beta^2)) > 0``;
      ``F_B <= mu0 N_B`` -> ``r <= r_rock(mu0)`` (:func:`rock_stick_limit`).
    * slide-rock (B slides left with ``F_B = +mu N_B``, A open):
      ``I thdd = -N_B (b - mu h)`` and ``N_B = M (g + b thdd)`` give
      ``thdd = 3 g (mu - beta) / (h (1 + 4 beta^2 - 3 mu beta))`` and
      ``N_B = M g (1 + beta^2) / (1 + 4 beta^2 - 3 mu beta)``; A lifts
      (``thdd > 0``) and ``N_B > 0`` need
      ``beta < mu < (1 + 4 beta^2)/(3 beta)``; B's slip acceleration
      ``Xdd + h thdd = g (r_rock(mu) - r) < 0`` needs ``r > r_rock(mu)``.
      Slip of B to the right, and every mode pivoting on A, are never
      consistent for ``a > 0`` (the friction moment would turn the body the
      wrong way), nor is free flight (Ydd = -g).

    With ``mu = mu0`` exactly one mode is consistent for every ``r``:
    rest for ``r <= min(mu, beta)``; then slide if ``mu <= beta``; otherwise
    rock for ``beta < r <= r_rock(mu)`` and slide-rock for ``r > r_rock(mu)``
    (no slide-rock if ``mu >= (1 + 4 beta^2)/(3 beta)``).

    Several modes can be consistent only when ``mu < mu0`` (rest and slide
    for ``mu < r <= min(mu0, beta)``; rock and slide for
    ``mu <= beta < r <= r_rock(mu0)``; rock and slide-rock for
    ``r_rock(mu) < r <= r_rock(mu0)``); slide and slide-rock never overlap.
    Rule used here: a site sticks whenever its sticking hypothesis is
    consistent (static friction can hold it), i.e. the priority is
    rest > rock > slide / slide-rock.  With this rule every ``r > 0`` gets
    exactly one mode.  On a boundary value itself the lower mode is
    returned (rest for ``r = min(mu0, beta)``, rock for ``r = r_rock(mu0)``).

    Sources: Shenton (1996), "Criteria for initiation of slide, rock, and
    slide-rock rigid-body modes", J. Eng. Mech. 122(7), 690-693; Ishiyama
    (1982), Earthquake Eng. Struct. Dyn. 10(5), 635-650 (rest/slide/rock).
    """
    _check_block(b, h)
    _check_friction(mu0, mu)
    beta = b / h
    r = abs(float(a_over_g))
    if r <= min(mu0, beta):
        return "rest"
    if r > beta and r <= rock_stick_limit(mu0, beta):
        return "rock"
    if mu <= beta:
        # r > min(mu0, beta) >= mu here, so the slip acceleration is negative
        return "slide"
    d = 1.0 + 4.0 * beta**2 - 3.0 * beta * mu
    if d > 0.0 and r > rock_stick_limit(mu, beta):
        return "slide-rock"
    raise AssertionError("unreachable: no consistent initiation mode")  # pragma: no cover


def initiation_intervals(mu0, mu, b, h):
    """Partition of ``a/g > 0`` into ``(lo, hi, mode)`` intervals.

    Each interval is ``lo < r <= hi`` (the first one starts at 0, the last
    one ends at ``inf``).  Closed forms (``beta = b/h``):

    * ``mu0 <= beta``: rest up to ``mu0``, then slide (rock is impossible:
      ``r_rock(mu0) <= beta``).
    * ``mu0 > beta``: rest up to ``beta``; rock up to ``r_rock(mu0)``
      (``inf`` if ``mu0 >= (1 + 4 beta^2)/(3 beta)``); then slide if
      ``mu <= beta``, slide-rock if ``mu > beta``.
    """
    _check_block(b, h)
    _check_friction(mu0, mu)
    beta = b / h
    if mu0 <= beta:
        return [(0.0, mu0, "rest"), (mu0, math.inf, "slide")]
    r_rock = rock_stick_limit(mu0, beta)
    out = [(0.0, beta, "rest"), (beta, r_rock, "rock")]
    if math.isfinite(r_rock):
        out.append((r_rock, math.inf, "slide" if mu <= beta else "slide-rock"))
    return out


def initiation_boundaries(mu0, mu, b, h):
    """The ``a/g`` values where :func:`initiation_mode` changes, increasing.

    ``[min(mu0, beta)]`` followed by ``r_rock(mu0)`` when ``mu0 > beta`` and
    it is finite (see :func:`initiation_intervals`).  The mode at a boundary
    value itself is the one below it.
    """
    return [hi for (_, hi, _) in initiation_intervals(mu0, mu, b, h)[:-1]]


# ---------------------------------------------------------------------------
# 2. Newmark's sliding block, rectangular pulse
# ---------------------------------------------------------------------------


def newmark_rectangular_pulse(A, t_p, mu, g):
    """Newmark's rigid-plastic block on flat ground, rectangular pulse.

    Ground acceleration ``a_X = A`` for ``0 <= t < t_p``, then 0; the block
    sticks before.  Friction force ``mu M g`` (static = dynamic = mu).
    Relative to the base, for ``A > mu g`` the block slides backwards
    (against the pulse) with relative acceleration ``-(A - mu g)`` during the
    pulse and is braked by ``+mu g`` afterwards::

        v_peak  = (A - mu g) t_p                 (at t = t_p)
        t_stop  = A t_p / (mu g)                 (total impulse: A t_p = mu g t_stop)
        d_slip  = (A - mu g) t_p^2 / 2 + v_peak^2 / (2 mu g)
                = A t_p^2 (A - mu g) / (2 mu g)
                = V^2 / (2 mu g) * (1 - mu g / A),  V = A t_p

    (the last line is Newmark 1965, Geotechnique 15(2), 139-160, eq. for a
    single rectangular pulse, with N g = mu g).  ``A <= mu g``: no slip.

    Returns a dict: ``slip`` (>= 0), ``slip_X`` (signed relative displacement
    of the block in the base frame, opposite in sign to ``A``), ``t_stop``
    (time sticking returns; 0 if it never slips), ``v_peak`` (>= 0),
    ``v_peak_X`` (signed), ``t_peak``.
    """
    if not (t_p > 0 and g > 0 and mu > 0):
        raise ValueError("need t_p > 0, g > 0, mu > 0")
    s = math.copysign(1.0, A)
    a = abs(A)
    if a <= mu * g:
        return {"slip": 0.0, "slip_X": 0.0, "t_stop": 0.0, "v_peak": 0.0, "v_peak_X": 0.0, "t_peak": 0.0}
    v_peak = (a - mu * g) * t_p
    d = a * t_p**2 * (a - mu * g) / (2.0 * mu * g)
    return {"slip": d, "slip_X": -s * d, "t_stop": a * t_p / (mu * g), "v_peak": v_peak, "v_peak_X": -s * v_peak, "t_peak": t_p}


# ---------------------------------------------------------------------------
# 3. corner impact with friction-limited impulse
# ---------------------------------------------------------------------------


def corner_impact_stick_threshold(b, h):
    """``mu0`` needed for the corner impact to stick: ``3 b h / (b^2 + 4 h^2)``.

    Equals ``3 beta / (4 + beta^2)``; independent of ``E`` (both impulses
    scale with ``1 + E``).  See :func:`corner_impact`.
    """
    _check_block(b, h)
    return 3.0 * b * h / (b**2 + 4.0 * h**2)


def corner_impact(b, h, mu, mu0, e=0.0):
    """Impact of corner A while rocking on B, at theta = 0 ("newton:E").

    Before: the body turns about B with ``omega- < 0`` (clockwise), B at
    rest, so ``v_G- = omega- x (G - B) = (-h omega-, b omega-)`` (right and
    down) and ``v_A- = omega- x (A - B) = omega- x (2b, 0) = (0, 2 b omega-)``:
    at theta = 0 corner A moves *straight down*, with no horizontal
    velocity (A - B is horizontal), so the impact starts without slip.

    Impulse ``P = (P_t, P_n)`` at A; ``v+ = v- + W P`` with the Delassus
    matrix of A (``M R^2 W``)::

        [[b^2 + 4 h^2, 3 b h], [3 b h, 4 b^2 + h^2]],  det = 4 R^4

    Normal law ``v_An+ = -E v_An- = -2 E b omega-``.

    * stick (``v_At+ = 0``): ``P_t / P_n = -3 b h / (b^2 + 4 h^2)`` (friction
      to the LEFT: a purely normal impulse would make A slip to the right),
      ``P_n = -(1 + E) M b omega- (b^2 + 4 h^2) / (2 R^2)``,
      ``P_t = (1 + E) M omega- 3 b^2 h / (2 R^2)`` and
      ``omega+/omega- = 1 - 1.5 (1 + E) sin^2(alpha)``; for E = 0 this is
      Housner's ``1 - 1.5 sin^2 alpha = 1 - M R^2 (1 - cos 2 alpha) / I_O``
      (angular momentum about A conserved).  Valid iff
      ``mu0 >= 3 b h / (b^2 + 4 h^2)``.
    * slide (otherwise): A slides right throughout (its slip velocity
      ``P_n (3 b h - mu (b^2 + 4 h^2)) / (M R^2)`` keeps its sign, no
      reversal, so Newton's and Poisson's laws coincide), ``P_t = -mu P_n``,
      ``P_n = -2 (1 + E) M b omega- R^2 / D``, ``D = 4 b^2 + h^2 - 3 mu b h``::

          omega+/omega- = 1 - 6 (1 + E) b (b - mu h) / D
          (E = 0)      = (1 - 2 beta^2 + 3 mu beta) / (1 + 4 beta^2 - 3 mu beta)

      which rises from ``(1 - 2 beta^2)/(1 + 4 beta^2)`` at mu = 0 (purely
      vertical impulse) to Housner's value at the stick threshold.

    B: ``v_Bn+ = v_An+ - 2 b omega+ = -2 b omega- (E + omega+/omega-)``.
    B separates iff ``E + omega+/omega- > 0``; in the stick case this is
    ``1 - 1.5 sin^2 alpha > 0``, i.e. ``b/h < sqrt(2)``, for every E; for
    mu = 0 and E = 0 it is ``b/h < 1/sqrt(2)``.  Otherwise B would be pushed
    into the ground, a second impulse at B would be needed, and this
    single-impulse result is *not* the full impact (``B_penetrates`` True).

    Returns (for ``omega- < 0``; all results are linear in omega-):
    ``ratio`` (omega+/omega-), ``vG_over_omega`` ((Xd+, Yd+)/omega-),
    ``Pn_over_M_omega_b`` and ``Pt_over_M_omega_b`` (P/(M omega- b), signed:
    negative P_n/(...) means an upward impulse because omega- < 0),
    ``energy_loss`` (1 - T+/T-, ``T- = I_O omega-^2/2``), ``regime``
    ("stick"/"slide"), ``mu_stick`` (threshold), ``vA_minus_over_omega``,
    ``vA_plus_over_omega``, ``vB_plus_over_omega``, ``B_separates``,
    ``B_penetrates``.

    Sources: Housner (1963), BSSA 53(2), 403-417 (stick limit); the sliding
    case is the planar rigid-body impact with Coulomb friction and Newton
    restitution (Whittaker/Routh; Brach 1991, "Mechanical Impact Dynamics";
    Stronge 2000, "Impact Mechanics"), applied to the block as in Shenton &
    Jones (1991), J. Eng. Mech. 117(10); the closed form above is derived
    here.
    """
    _check_block(b, h)
    _check_friction(mu0, mu)
    if not (0.0 <= e <= 1.0):
        raise ValueError("need 0 <= e <= 1")
    R2 = b**2 + h**2
    k = 1.0 + e
    mu_stick = corner_impact_stick_threshold(b, h)
    if mu0 >= mu_stick:
        regime = "stick"
        pn = -k * (b**2 + 4.0 * h**2) / (2.0 * R2)  # P_n / (M omega- b)
        pt = k * 3.0 * b * h / (2.0 * R2)  # P_t / (M omega- b)
        ratio = 1.0 - 1.5 * k * b**2 / R2
    else:
        regime = "slide"
        D = 4.0 * b**2 + h**2 - 3.0 * mu * b * h  # > 0 since mu < mu_stick
        pn = -2.0 * k * R2 / D
        pt = -mu * pn
        ratio = 1.0 - 6.0 * k * b * (b - mu * h) / D
    # velocities / omega-
    xd = -h + pt * b  # Xd+ = -h omega- + P_t / M
    yd = b + pn * b  # Yd+ =  b omega- + P_n / M
    vA = (xd + ratio * h, yd + ratio * b)
    vB = (xd + ratio * h, yd - ratio * b)
    T_plus = 0.5 * (xd**2 + yd**2) + 0.5 * (R2 / 3.0) * ratio**2
    T_minus = 0.5 * (4.0 * R2 / 3.0)
    # B separates if its normal velocity after is upward: vB[1]*omega- > 0
    sep = vB[1] < 0.0
    return {
        "regime": regime,
        "ratio": ratio,
        "vG_over_omega": (xd, yd),
        "Pn_over_M_omega_b": pn,
        "Pt_over_M_omega_b": pt,
        "energy_loss": 1.0 - T_plus / T_minus,
        "mu_stick": mu_stick,
        "vA_minus_over_omega": (0.0, 2.0 * b),
        "vA_plus_over_omega": vA,
        "vB_plus_over_omega": vB,
        "B_separates": bool(sep),
        "B_penetrates": bool(vB[1] > 0.0),
    }


# ---------------------------------------------------------------------------
# 4. uplift time under a sine
# ---------------------------------------------------------------------------


def uplift_time_sine(A, f, b, h, g):
    """First time ``|A sin(2 pi f t)|`` exceeds the uplift level ``g b/h``.

    The seated moment about the trailing corner changes sign at
    ``|a_X| = g b/h`` (see :func:`initiation_mode`, rest limit), and
    ``|a_X|`` first reaches it in the first quarter period::

        t_up = asin(g b / (h |A|)) / (2 pi f)

    (for A < 0 the block pivots on A instead of B, same time).  ``None`` if
    ``|A| <= g b/h`` (never exceeded).  Rocking (rather than sliding)
    starts there only if ``mu0 > b/h`` (Housner 1963; Ishiyama 1982);
    with ``mu0 <= b/h`` the block slides first, at ``|a_X| = mu0 g``.
    """
    _check_block(b, h)
    if not (f > 0 and g > 0):
        raise ValueError("need f > 0, g > 0")
    thr = g * b / h
    if abs(A) <= thr:
        return None
    return math.asin(thr / abs(A)) / (2.0 * math.pi * f)


# ---------------------------------------------------------------------------
# 5. free fall of the base
# ---------------------------------------------------------------------------


def flight_time_free_fall(aY_const, g):
    """Lift-off when the base accelerates down faster than gravity.

    Seated, the normal force is ``N = M (g + a_Y)``; for ``a_Y < -g`` it
    would be negative, so contact is lost at t = 0.  Relative to the base
    the block (no rotation, no horizontal motion) then accelerates upward
    with ``-(g + a_Y) > 0``::

        Y_G(t) - h = -(g + a_Y) t^2 / 2     (t >= 0)

    and it stays airborne for as long as ``a_Y`` stays below ``-g``
    (``flight_duration = inf`` for a constant ``a_Y``).  For
    ``a_Y >= -g`` the block stays seated (``N >= 0``; ``a_Y = -g`` is the
    weightless limit).

    Returns a dict: ``lifts_off``, ``t_liftoff`` (0.0 or None),
    ``rel_accel_Y``, ``flight_duration``, and ``gap`` (callable
    ``t -> Y_G(t) - h``, NumPy-vectorised).
    """
    if not g > 0:
        raise ValueError("need g > 0")
    lifts = aY_const < -g
    acc = -(g + aY_const) if lifts else 0.0

    def gap(t, _acc=acc):
        t = np.asarray(t, dtype=float)
        return 0.5 * _acc * np.maximum(t, 0.0) ** 2

    return {
        "lifts_off": bool(lifts),
        "t_liftoff": 0.0 if lifts else None,
        "rel_accel_Y": acc,
        "flight_duration": math.inf if lifts else 0.0,
        "gap": gap,
    }
