"""Layout of the packed state, the site states and the parameter slots.

State vector ``y`` (length ``NY``, every state of the body)::

    [X, Y, theta, s1_A, s2_A, s1_B, s2_B,          positions (NQ)
     X', Y', theta', s1_A', s2_A', s1_B', s2_B',   rates
     W, D_f, D_i, slip]                             running integrals

``s1_k, s2_k`` are the contact parameters of site k (body and base
profile) while it is closed.  The running integrals are the work ``W`` of
the d'Alembert force on the body, the energy ``D_f`` dissipated by sliding
friction, the energy ``D_i`` removed by impacts, and the distance slid (the mean
over the sliding sites: both, on flat ground, slide alike).

Each site has a contact state (like a constraint-state array): ``OPEN``,
``STICK`` (closed, rolling without slip) or ``SLIP`` (closed, sliding with
direction ``sig[k]`` = +1 or -1 along the common tangent), and a feature:
the profile itself (0) or, for a finite body face, one of its end corners
(1: the low end, 2: the high end).  The states of the body (MODEL.md
section 4) are combinations of site states, see :func:`mode_of`.
"""

from .._jit import njit

NSITE = 2
IX, IY, ITH = 0, 1, 2
NQ = 7  # positions; the rates follow at NQ
IW, IDF, IDI, ISLIP = 14, 15, 16, 17
NY = 18
#: components in the error norm: the positions and rates (not the integrals)
NERR = 14
#: the error norm is an RMS over a body and one site (10 components); the
#: parameters of a site that is not closed do not move and add no error
ERR_DIM = 10.0

# site states
OPEN = 0
STICK = 1
SLIP = 2

# states of the body (derived from the site states)
SEATED = 0
ROCK_STICK = 1
ROCK_SLIP = 2
FLIGHT = 3
SLIDING = 4
MODE_NAMES = ("seated", "rocking-stick", "rocking-slip", "free-flight", "sliding")

# packed model parameters P
(P_M, P_I, P_G, P_MU, P_MU0, P_BILATERAL, P_ROCK, P_SIDE0, P_SIDE1, P_ARM, P_FALL, P_FALL_ANGLE,
 P_SLIDE) = range(13)  # fmt: skip
NP = 13


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def s_index(k):
    """Index of ``s1`` of site k in ``y`` (``s2`` follows)."""
    return 3 + 2 * k


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def mode_of(cs):
    """State of the body from the site states ``cs``; the pivot (-1 if none)."""
    a = cs[0]
    b = cs[1]
    if a != OPEN and b != OPEN:
        return (SLIDING if a == SLIP and b == SLIP else SEATED), -1
    if a == OPEN and b == OPEN:
        return FLIGHT, -1
    k = 0 if a != OPEN else 1
    return (ROCK_STICK if cs[k] == STICK else ROCK_SLIP), k


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def holds_pull(P, cs, feat, k):
    """Whether closed site k may pull: the bilateral pivot of a rocking body, on its face.

    The paper's contact "without failure" is the face on its base; an end
    corner (past the face) is a unilateral contact.
    """
    mode, pivot = mode_of(cs)
    return P[P_BILATERAL] > 0.5 and pivot == k and feat[k] == 0
