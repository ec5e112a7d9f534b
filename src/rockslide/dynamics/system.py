"""Inspect the augmented system of a state (Python-level view of the kernels)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..contact.jacobians import constraint_terms, rolling_terms
from ..errors import ParameterError
from .augmented import L_LAM, L_NR, L_NS, L_S, NMAX, assemble, contact_solve
from .state import NQ, NSITE, NY, OPEN, SLIP, STICK, s_index


@dataclass(frozen=True)
class AugmentedSystem:
    """The augmented matrix of one state, its right-hand side and solution.

    ``matrix @ z = rhs`` with ``z = [q'', s'', lam, (lam_t)]`` over the
    closed sites; ``M``, ``Cq``, ``Cs``, ``B`` and ``gamma`` are the blocks
    named in :mod:`rockslide.dynamics.augmented`, stacked over the closed
    sites (``B``: one row per sticking site).  ``lam_n``/``lam_t`` are the
    first closed site's; ``forces`` maps each closed site to its pair.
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
    forces: dict


def augmented_system(model, y, mode="stick", pivot="A", aX=0.0, aY=0.0, sigma=1.0) -> AugmentedSystem:
    """Assemble and solve the augmented system for state ``y`` (length 18, see ``Model.rest_state``).

    ``mode``: ``"stick"`` (no slide) or ``"slip"`` (slide, friction folded
    in with slip direction ``sigma``) on the closed site ``pivot``, or
    ``"sliding"`` (both sites closed and sliding; ``sigma`` a pair of slip
    directions or one for both).
    """
    modes = ("stick", "slip", "sliding")
    if mode not in modes:
        raise ParameterError("mode", mode, "'stick', 'slip' or 'sliding'")
    names = [s.name for s in model.sites]
    if pivot not in names:
        raise ParameterError("pivot", pivot, "one of " + ", ".join(names))
    y = np.asarray(y, dtype=float)
    if y.shape != (NY,):
        raise ParameterError("y", y.shape, f"a state vector of length {NY}")
    P, S = model.pack()
    cs = np.full(NSITE, OPEN, dtype=np.int64)
    sig = np.zeros(NSITE)
    if mode == "sliding":
        cs[:] = SLIP
        sig[:] = np.broadcast_to(np.asarray(sigma, dtype=float), (NSITE,))
    else:
        k = names.index(pivot)
        cs[k] = STICK if mode == "stick" else SLIP
        sig[k] = float(sigma)
    feat = np.zeros(NSITE, dtype=np.int64)
    A = np.empty((NMAX, NMAX))
    rhs = np.empty(NMAX)
    lay = np.empty((NSITE, 5), dtype=np.int64)
    lam2 = np.empty((NSITE, 2))
    sn = np.ones(NSITE)
    z = contact_solve(cs, sig, sn, feat, y, aX, aY, P, S, lay, lam2, A.copy(), rhs.copy())
    n = assemble(cs, sig, sn, feat, y, aX, aY, P, S, A, rhs, lay)
    z = z[:n].copy()
    blocks: dict[str, list] = {"C": [], "Cq": [], "Cs": [], "B": [], "gamma": []}
    sdd, lam = [], []
    forces = {}
    for k in range(NSITE):
        if cs[k] == OPEN:
            continue
        site = S[k, feat[k]]
        i0 = s_index(k)
        C = np.empty(3)
        Cq = np.empty((3, 3))
        Cs = np.empty((3, 2))
        gam = np.empty(3)
        constraint_terms(site, y[0:3], y[i0 : i0 + 2], y[NQ : NQ + 3], y[NQ + i0 : NQ + i0 + 2], C, Cq, Cs, gam)
        B = np.empty(3)
        rolling_terms(site, y[0:3], y[i0 : i0 + 2], y[NQ : NQ + 3], y[NQ + i0 : NQ + i0 + 2], B)
        nr, ns = lay[k, L_NR], lay[k, L_NS]
        blocks["C"].append(C[:nr])
        blocks["Cq"].append(Cq[:nr])
        blocks["gamma"].append(gam[:nr])
        cs_block = np.zeros((nr, 2 * NSITE))
        cs_block[:, 2 * k : 2 * k + ns] = Cs[:nr, :ns]
        blocks["Cs"].append(cs_block)
        if cs[k] == STICK:
            blocks["B"].append(B)
        sdd.append(z[lay[k, L_S] : lay[k, L_S] + ns])
        lam.append(z[lay[k, L_LAM] : lay[k, L_LAM] + nr])
        forces[names[k]] = (float(lam2[k, 0]), float(lam2[k, 1]))
    first = next(iter(forces.values()))
    Cs_all = np.vstack(blocks["Cs"])
    used = np.any(Cs_all != 0.0, axis=0)
    return AugmentedSystem(
        mode, A[:n, :n].copy(), rhs[:n].copy(), z, np.diag([model.body.M, model.body.M, model.body.I]),
        np.vstack(blocks["Cq"]), Cs_all[:, used], np.array(blocks["B"]).reshape(-1, 3), np.concatenate(blocks["gamma"]),
        np.concatenate(blocks["C"]), z[:3].copy(), np.concatenate(sdd), np.concatenate(lam), first[0], first[1], forces,
    )  # fmt: skip
