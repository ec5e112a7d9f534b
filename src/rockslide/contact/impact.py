"""Impact laws at recontact (MODEL.md section 4; the paper gives none).

An impact law maps the body's velocities just before a site closes to
those just after.  It sees the contact frames of both sites (point
relative to G, base normal ``n``, tangent ``t`` = ``n`` turned by -90
degrees, whether the site touches the base) and returns an
:class:`ImpactOutcome`.  Every law here is a new class: ``housner``,
``ratio:ETA`` and ``newton:E``.

With the rows ``N_k = (n_k, r_k x n_k)`` and ``T_k = (t_k, r_k x t_k)`` the
material velocity of site k is ``(N_k qd, T_k qd)`` and an impulse
``(P_n, P_t)`` at site k changes the velocities by
``Minv (N_k^T P_n + T_k^T P_t)``.

Physical assumptions: the impact is instantaneous and the body rigid, so
positions do not change during it; gravity and the base excitation give no
impulse; contact is at single points.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .._jit import njit
from ..errors import ParameterError, check_range
from .geometry import body_point, closest_contact, nearest_feature
from .impact_kernels import GAP_CLOSE, LAW_NEWTON, LAW_RATIO, LAW_STICK, RATIO_ROUNDOFF, V_TOL, kinetic


@dataclass(frozen=True)
class ContactFrame:
    """A site's contact frame at an impact (base frame, relative to G)."""

    name: str
    r: np.ndarray
    n: np.ndarray
    touching: bool

    @property
    def t(self) -> np.ndarray:
        return np.array([self.n[1], -self.n[0]])

    def N(self) -> np.ndarray:
        return np.array([self.n[0], self.n[1], self.r[0] * self.n[1] - self.r[1] * self.n[0]])

    def T(self) -> np.ndarray:
        t = self.t
        return np.array([t[0], t[1], self.r[0] * t[1] - self.r[1] * t[0]])


@dataclass(frozen=True)
class ImpactOutcome:
    """What an impact did: velocities after, impulses, energy removed, regime.

    ``v``: ``(Xd, Yd, thetad)`` after; ``impulse``: ``(P_n, P_t)`` at the
    impacting site (N s); ``impulses``: the same for every site that took
    one; ``energy_lost``: kinetic energy removed (J); ``regime``:
    ``"stick"`` or ``"slide"`` at the impacting site; ``seated``: both
    sites hold and the body stops on them.
    """

    v: np.ndarray
    impulse: tuple
    energy_lost: float
    regime: str
    impulses: dict = field(default_factory=dict)
    seated: bool = False


def _outcome(qd, v, Mdiag, frames, rows, P, regime, j, seated=False):
    imp = {}
    for (k, kind), p in zip(rows, P, strict=True):
        pn, pt = imp.get(frames[k].name, (0.0, 0.0))
        imp[frames[k].name] = (pn + p, pt) if kind == "n" else (pn, pt + p)
    return ImpactOutcome(
        np.asarray(v, dtype=float), imp.get(frames[j].name, (0.0, 0.0)), kinetic(qd, Mdiag) - kinetic(v, Mdiag),
        regime, imp, seated,
    )  # fmt: skip


def _solve_rows(qd, Mdiag, frames, rows, target, friction=()):
    """Impulses on ``rows`` that give the ``target`` row velocities after.

    ``rows``: ``(site, "n" | "t")``; ``friction``: ``(site, s, mu)`` adds a
    tangential impulse ``s mu P_n`` tied to the normal one of that site.
    Returns ``(v_after, P)`` or ``None`` if singular.
    """
    Minv = 1.0 / Mdiag
    D = [frames[k].N() if kind == "n" else frames[k].T() for k, kind in rows]
    # the generalised impulse of each unknown (a normal one carries its friction)
    Gen = []
    for (k, kind), d in zip(rows, D, strict=True):
        g = d.copy()
        for kf, s, mu in friction:
            if kf == k and kind == "n":
                g = g + s * mu * frames[k].T()
        Gen.append(g)
    D = np.array(D)
    Gen = np.array(Gen)
    W = D @ (Minv[:, None] * Gen.T)
    rhs = np.asarray(target, dtype=float) - D @ qd
    try:
        P = np.linalg.solve(W, rhs)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(P)):
        return None
    return qd + Minv * (Gen.T @ P), P


def sticking_impact(qd, r, Mdiag) -> np.ndarray:
    """Velocities after a plastic, sticking impact at a contact point ``r`` (rel. G).

    Solves ``M (qd+ - qd-) = Jc^T P``, ``Jc qd+ = 0``: the body then turns
    about the contact point, and its angular momentum about that point is
    conserved.
    """
    Jc = np.array([[1.0, 0.0, -r[1]], [0.0, 1.0, r[0]]])
    Minv = 1.0 / Mdiag
    W = (Jc * Minv) @ Jc.T
    P = np.linalg.solve(W, -(Jc @ qd))
    return qd + Minv * (Jc.T @ P)


def _plastic(qd, Mdiag, frames, j, v_after):
    """Outcome of a plastic sticking law with velocities ``v_after`` at site j.

    If the other site touches and would be pushed into the base, both
    sites hold: the body stops on both (``seated``).
    """
    o = 1 - j
    fo = frames[o]
    rows = [(j, "n"), (j, "t")]
    if fo.touching and float(fo.N() @ v_after) < -V_TOL:
        zero = np.zeros(3)
        # the impulses of two holding sites are not unique: the least-norm set
        D = np.array([frames[j].N(), frames[j].T(), fo.N(), fo.T()])
        P = np.linalg.lstsq(D.T, Mdiag * (zero - qd), rcond=None)[0]
        return _outcome(qd, zero, Mdiag, frames, rows + [(o, "n"), (o, "t")], P, "stick", j, seated=True)
    # the impulse in the contact frame: the force rows of M dv = N^T P_n + T^T P_t
    dv = Mdiag * (v_after - qd)
    P = np.array([frames[j].n @ dv[:2], frames[j].t @ dv[:2]])
    return _outcome(qd, v_after, Mdiag, frames, rows, P, "stick", j)


class ImpactLaw:
    """Base of the impact laws: ``apply`` returns an :class:`ImpactOutcome`."""

    name = "impact"

    def apply(self, qd, frames, j, pivot, Mdiag, mu, mu0) -> ImpactOutcome:
        """Impact at site ``j`` with contact frames ``frames`` (one per site).

        ``pivot``: the site the body rocked on before (or ``None``);
        ``mu``, ``mu0``: the dynamic and static friction coefficients.
        """
        return _plastic(qd, Mdiag, frames, j, sticking_impact(qd, frames[j].r, Mdiag))

    def spec(self) -> str:
        return self.name

    def plastic(self) -> ImpactLaw:
        """The law without normal restitution (for the end of a bouncing series)."""
        return self

    def kernel(self) -> tuple[int, tuple[float, ...]] | None:
        """The compiled twin ``(code, params)`` in :mod:`~rockslide.contact.impact_kernels`.

        ``None`` (a law written in Python only, such as a subclass with its
        own ``apply``): runs use the Python loop.
        """
        return None


@dataclass(frozen=True)
class Housner(ImpactLaw):
    """Plastic sticking impact, angular momentum about the new pivot conserved.

    For a uniform rectangular block: ``theta'+ = (1 - 1.5 sin^2 alpha) theta'-``.
    No friction limit is applied to the impulse (the new site sticks).
    """

    name = "housner"

    def kernel(self):
        return (LAW_STICK, ()) if type(self) is Housner else None


@dataclass(frozen=True)
class Ratio(ImpactLaw):
    """``theta'+ = eta theta'-`` for a rotational impact, new site sticking.

    The velocity of G follows from rotation about the new contact point.  An
    impact caused by the sliding translation, or one from free flight, has
    no such ratio and follows :class:`Housner`.  Impacts never add energy:
    where ``eta`` would (the new contact point farther from G than the old,
    or a sliding pivot whose translation the ratio does not see), the ratio
    is capped at the value that keeps the kinetic energy.
    """

    eta: float = 1.0
    name = "ratio"

    def __post_init__(self):
        check_range("eta", self.eta, 0.0, 1.0)

    def apply(self, qd, frames, j, pivot, Mdiag, mu, mu0):
        r_new = frames[j].r
        rotational = False
        if pivot is not None:
            d = r_new - frames[pivot].r
            n = frames[j].n
            rotational = qd[2] * (-d[1] * n[0] + d[0] * n[1]) < 0.0
        if not rotational:
            return _plastic(qd, Mdiag, frames, j, sticking_impact(qd, r_new, Mdiag))
        w = self.eta * qd[2]
        # v_G = w k x (r_G - r_c) = w k x (-r_new)
        v = np.array([w * r_new[1], -w * r_new[0], w])
        T_before, T_after = kinetic(qd, Mdiag), kinetic(v, Mdiag)
        if T_after > T_before * (1.0 + RATIO_ROUNDOFF):
            # impacts never add energy: the ratio is capped where it would (the new pivot
            # farther from G than the old, or a sliding pivot's translation)
            v *= math.sqrt(T_before / T_after)
        return _plastic(qd, Mdiag, frames, j, v)

    def spec(self) -> str:
        return f"ratio:{self.eta:g}"

    def kernel(self):
        return (LAW_RATIO, (float(self.eta),)) if type(self) is Ratio else None


@dataclass(frozen=True)
class Newton(ImpactLaw):
    """Newton's restitution ``E`` with Coulomb friction on the impulse.

    At the impacting site the normal velocity after is ``-E`` times the one
    before.  The site sticks if the plastic sticking impulse (zero contact
    velocity after) needs ``|P_t| <= mu0 P_n``; the impulse is then ``1 + E``
    times that one (Poisson's hypothesis: the contact velocity after is
    ``-E`` times the one before, and no energy is made).  Otherwise it
    slides throughout the impact with ``|P_t| = mu P_n``, the friction
    impulse in the sense the sticking one would have had; a sliding impact
    that would make energy is taken plastic.  A touching site that the impact would push into the
    base takes an impulse too (normal velocity zero after, stick or slide
    by the same rule); the cases are enumerated and the first consistent
    one (impulses pushing, friction in its cone, sliding against the slip
    after) is taken, sticking before sliding.
    """

    E: float = 0.0
    name = "newton"

    def __post_init__(self):
        check_range("E", self.E, 0.0, 1.0)

    def spec(self) -> str:
        return f"newton:{self.E:g}"

    def plastic(self) -> Newton:
        return Newton(0.0)

    def kernel(self):
        return (LAW_NEWTON, (float(self.E),)) if type(self) is Newton else None

    def _single(self, qd, Mdiag, frames, j, mu, mu0):
        rows = [(j, "n"), (j, "t")]
        Minv = 1.0 / Mdiag
        plastic = _solve_rows(qd, Mdiag, frames, rows, [0.0, 0.0])
        if plastic is not None:
            _, Pc = plastic
            # (unlimited friction, as in the no-slide model, always sticks)
            if (Pc[0] >= 0.0 and abs(Pc[1]) <= mu0 * Pc[0] * (1 + 1e-12)) or not math.isfinite(mu0):
                # sticking: (1 + E) times the plastic sticking impulse (Poisson), so the
                # contact velocity after is -E times the one before and no energy is made
                P = (1.0 + self.E) * Pc
                return "stick", qd + Minv * (frames[j].N() * P[0] + frames[j].T() * P[1]), P, rows
            s = 1.0 if Pc[1] >= 0.0 else -1.0
        else:
            s = -1.0 if float(frames[j].T() @ qd) > 0.0 else 1.0
        vn = float(frames[j].N() @ qd)
        sol = _solve_rows(qd, Mdiag, frames, [(j, "n")], [-self.E * vn], friction=[(j, s, mu)])
        if sol is None:  # a degenerate sliding impulse: the plastic sticking one
            v = sticking_impact(qd, frames[j].r, Mdiag)
            dv = Mdiag * (v - qd)
            return "stick", v, np.array([frames[j].n @ dv[:2], frames[j].t @ dv[:2]]), rows
        v, P = sol
        if kinetic(v, Mdiag) > kinetic(qd, Mdiag) * (1.0 + 1e-9):
            # Newton's rule with a sliding impulse can make energy (slip reversing
            # within the impact): that impact is taken plastic
            v, P = _solve_rows(qd, Mdiag, frames, [(j, "n")], [0.0], friction=[(j, s, mu)])
        return "slide", v, np.array([P[0], s * mu * P[0]]), rows

    def apply(self, qd, frames, j, pivot, Mdiag, mu, mu0):
        regime, v, P, rows = self._single(qd, Mdiag, frames, j, mu, mu0)
        o = 1 - j
        if not (frames[o].touching and float(frames[o].N() @ v) < -V_TOL):
            return _outcome(qd, v, Mdiag, frames, rows, P, regime, j)
        return self._two_sites(qd, Mdiag, frames, j, mu, mu0)

    def _two_sites(self, qd, Mdiag, frames, j, mu, mu0):
        o = 1 - j
        vn_j = float(frames[j].N() @ qd)
        targets_n = {j: -self.E * vn_j, o: 0.0}
        # regimes per site: stick, or slide with the friction impulse along +t or -t
        for reg in itertools.product(("stick", 1.0, -1.0), repeat=2):
            rows, target, friction = [], [], []
            for k, rk in zip((j, o), reg, strict=True):
                rows.append((k, "n"))
                target.append(targets_n[k])
                if rk == "stick":
                    rows.append((k, "t"))
                    target.append(0.0)
                else:
                    friction.append((k, rk, mu))
            if len(rows) > 3:
                if self.E != 0.0:
                    continue
                # both sticking with E = 0: the body stops; least-norm impulses
                D = np.array([frames[k].N() if kind == "n" else frames[k].T() for k, kind in rows])
                P = np.linalg.lstsq(D.T, Mdiag * (-qd), rcond=None)[0]
                v = np.zeros(3)
            else:
                sol = _solve_rows(qd, Mdiag, frames, rows, target, friction)
                if sol is None:
                    continue
                v, P = sol
            ok = True
            full = []
            i = 0
            for k, rk in zip((j, o), reg, strict=True):
                pn = P[i]
                i += 1
                if rk == "stick":
                    pt = P[i]
                    i += 1
                    ok &= pn >= -1e-12 and abs(pt) <= mu0 * pn * (1 + 1e-12) + 1e-12
                else:
                    pt = rk * mu * pn
                    vt = float(frames[k].T() @ v)
                    ok &= pn >= -1e-12 and rk * vt <= V_TOL
                full.append((k, pn, pt))
            if not ok:
                continue
            rows_out = []
            vals = []
            for k, pn, pt in full:
                rows_out += [(k, "n"), (k, "t")]
                vals += [pn, pt]
            regime = "stick" if reg[0] == "stick" else "slide"
            return _outcome(qd, v, Mdiag, frames, rows_out, np.array(vals), regime, j, seated=bool(np.allclose(v, 0.0)))
        # no consistent two-site impulse: the plastic limit, both sites hold
        return _plastic(qd, Mdiag, frames, j, sticking_impact(qd, frames[j].r, Mdiag))


IMPACT_SPECS = "'housner', 'ratio:ETA' with ETA in [0, 1] or 'newton:E' with E in [0, 1]"


def parse_impact(value) -> ImpactLaw:
    """``"housner"``, ``"ratio:ETA"``, ``"newton:E"`` or an :class:`ImpactLaw`."""
    if isinstance(value, ImpactLaw):
        return value
    if isinstance(value, str):
        v = value.strip().lower()
        if v == "housner":
            return Housner()
        for prefix, cls, default in (("ratio", Ratio, 1.0), ("newton", Newton, 0.0)):
            if v == prefix or v.startswith(prefix + ":"):
                _, _, arg = v.partition(":")
                try:
                    return cls(float(arg) if arg else default)
                except ValueError:
                    raise ParameterError("impact", value, IMPACT_SPECS) from None
    raise ParameterError("impact", value, IMPACT_SPECS)


@njit(cache=True, _nrt=False, python="apart")
def frame_data(S, X, Y, theta, feat, out):
    """Per site k into ``out[k]``: contact point relative to G, base normal and gap.

    ``feat[k] < 0``: the site's nearest feature, else that feature.
    """
    for k in range(S.shape[0]):
        if feat[k] < 0:
            f, gap, s1, nx, ny = nearest_feature(S, k, X, Y, theta)
        else:
            f = feat[k]
            gap, s1, _, nx, ny = closest_contact(S[k, f], X, Y, theta)
        px, py, _, _ = body_point(S[k, f], X, Y, theta, s1)
        out[k, 0] = px - X
        out[k, 1] = py - Y
        out[k, 2] = nx
        out[k, 3] = ny
        out[k, 4] = gap


def contact_frames(model, S, q, feat=None) -> list:
    """The contact frames of every site of ``model`` at pose ``q = (X, Y, theta)``."""
    n = len(model.sites)
    fe = np.full(n, -1, dtype=np.int64) if feat is None else np.asarray(feat, dtype=np.int64)
    out = np.empty((n, 5))
    frame_data(S, float(q[0]), float(q[1]), float(q[2]), fe, out)
    return [
        ContactFrame(site.name, out[k, 0:2].copy(), out[k, 2:4].copy(), bool(out[k, 4] <= GAP_CLOSE)) for k, site in enumerate(model.sites)
    ]


def impact(model, q, v, site, law=None) -> ImpactOutcome:
    """The impact of ``site`` (its name) on the base for the body at ``q`` with velocities ``v``.

    ``q = (X, Y, theta)`` and ``v = (Xd, Yd, thetad)`` in the base frame;
    ``law``: an impact law or its name (the model's when ``None``).  The
    other site counts as the pivot before the impact if it touches the base;
    a site that does not move towards the base takes no impulse.  Returns
    the :class:`ImpactOutcome` (``.v``, ``.impulse``, ``.energy_lost``,
    ``.regime``).
    """
    names = [s.name for s in model.sites]
    if site not in names:
        raise ParameterError("site", site, "one of " + ", ".join(names))
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    for name, arr in (("q", q), ("v", v)):
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ParameterError(name, arr.tolist(), "three finite numbers (X, Y, theta) or their rates")
    law = model.impact if law is None else parse_impact(law)
    _, S = model.pack()
    frames = contact_frames(model, S, q)
    j = names.index(site)
    o = 1 - j
    pivot = o if frames[o].touching else None
    Mdiag = np.array([model.body.M, model.body.M, model.body.I])
    if float(frames[j].N() @ v) >= 0.0:
        # the site does not move towards the base: no impact
        return ImpactOutcome(v.copy(), (0.0, 0.0), 0.0, "stick", {})
    mu, mu0 = model.impact_friction
    return law.apply(v, frames, j, pivot, Mdiag, mu, mu0)
