"""Inspect the augmented system of a state (Python-level view of the kernels)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..contact.geometry import base_normal
from ..contact.jacobians import constraint_terms, rolling_terms
from ..errors import ParameterError
from .augmented import NMAX, assemble
from .linalg import solve_small
from .state import NQ, NY, SLIP, STICK


@dataclass(frozen=True)
class AugmentedSystem:
    """The augmented matrix of one state, its right-hand side and solution.

    ``matrix @ z = rhs`` with ``z = [q'', s'', lam, (lam_t)]``; ``M``, ``Cq``,
    ``Cs``, ``B`` and ``gamma`` are the blocks named in
    :mod:`rockslide.dynamics.augmented`.
    """

    mode: str
    matrix: np.ndarray
    rhs: np.ndarray
    z: np.ndarray
    M: np.ndarray
    Cq: np.ndarray
    Cs: np.ndarray
    B: np.ndarray
    gamma: np.ndarray
    C: np.ndarray
    qdd: np.ndarray
    sdd: np.ndarray
    lam: np.ndarray
    lam_n: float
    lam_t: float


def augmented_system(model, y, mode="stick", pivot="A", aX=0.0, aY=0.0, sigma=1.0) -> AugmentedSystem:
    """Assemble and solve the augmented system for state ``y`` (length 10).

    ``mode``: ``"stick"`` (no slide) or ``"slip"`` (slide, friction folded
    in with slip direction ``sigma``); ``pivot``: the closed site's name.
    """
    modes = {"stick": STICK, "slip": SLIP}
    if mode not in modes:
        raise ParameterError("mode", mode, "'stick' or 'slip'")
    names = [s.name for s in model.sites]
    if pivot not in names:
        raise ParameterError("pivot", pivot, "one of " + ", ".join(names))
    y = np.asarray(y, dtype=float)
    if y.shape != (NY,):
        raise ParameterError("y", y.shape, f"a state vector of length {NY}")
    P, S = model.pack()
    site = S[names.index(pivot)]
    A = np.empty((NMAX, NMAX))
    rhs = np.empty(NMAX)
    n, n_s, n_r = assemble(modes[mode], site, float(sigma), 1.0, y, aX, aY, P, A, rhs)
    matrix, b = A[:n, :n].copy(), rhs[:n].copy()
    z = solve_small(A.copy(), rhs.copy(), n)
    C = np.empty(3)
    Cq = np.empty((3, 3))
    Cs = np.empty((3, 2))
    gam = np.empty(3)
    constraint_terms(site, y[0:3], y[3:5], y[NQ : NQ + 3], y[NQ + 3 : NQ + 5], C, Cq, Cs, gam)
    B = np.empty(3)
    rolling_terms(site, y[0:3], y[3:5], y[NQ : NQ + 3], y[NQ + 3 : NQ + 5], B)
    il = 3 + n_s
    lam = z[il : il + n_r]
    nx, ny, _, _, _, _ = base_normal(int(site[7]), site[8:14], y[4])
    lam_n = float(nx * lam[0] + ny * lam[1])
    lam_t = float(z[il + n_r]) if mode == "stick" else float(-model.mu * sigma * abs(lam_n))
    return AugmentedSystem(
        mode, matrix, b, z, np.diag([model.body.M, model.body.M, model.body.I]), Cq[:n_r].copy(),
        Cs[:n_r, :n_s].copy(), B, gam[:n_r].copy(), C[:n_r].copy(), z[:3].copy(), z[3:il].copy(), lam.copy(),
        lam_n, lam_t,
    )  # fmt: skip
