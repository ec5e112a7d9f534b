"""Dormand-Prince 8(5,3), adaptive, with its seventh-order dense output (Hairer, Norsett and Wanner)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as npoly

from .base import ExplicitRK

# The coefficients of DOP853 (E. Hairer, S. P. Norsett, G. Wanner, Solving
# Ordinary Differential Equations I, 2nd ed., Springer 1993, and their code
# DOP853): the 12 stages of a step, the error weights of the fifth- and
# third-order estimates (over those stages and f at the step's end), and
# the three extra stages and the weights D of the dense output.
#: a[i] = {j: a_ij} of stage i (stage 0 has none)
_A = [
    {},
    {0: 0.05260015195876773},
    {0: 0.0197250569845379, 1: 0.0591751709536137},
    {0: 0.02958758547680685, 2: 0.08876275643042054},
    {0: 0.2413651341592667, 2: -0.8845494793282861, 3: 0.924834003261792},
    {0: 0.037037037037037035, 3: 0.17082860872947386, 4: 0.12546768756682242},
    {0: 0.037109375, 3: 0.17025221101954405, 4: 0.06021653898045596, 5: -0.017578125},
    {0: 0.03709200011850479, 3: 0.17038392571223998, 4: 0.10726203044637328, 5: -0.015319437748624402, 6: 0.008273789163814023},
    {
        0: 0.6241109587160757,
        3: -3.3608926294469414,
        4: -0.868219346841726,
        5: 27.59209969944671,
        6: 20.154067550477894,
        7: -43.48988418106996,
    },
    {
        0: 0.47766253643826434,
        3: -2.4881146199716677,
        4: -0.590290826836843,
        5: 21.230051448181193,
        6: 15.279233632882423,
        7: -33.28821096898486,
        8: -0.020331201708508627,
    },
    {
        0: -0.9371424300859873,
        3: 5.186372428844064,
        4: 1.0914373489967295,
        5: -8.149787010746927,
        6: -18.52006565999696,
        7: 22.739487099350505,
        8: 2.4936055526796523,
        9: -3.0467644718982196,
    },
    {
        0: 2.273310147516538,
        3: -10.53449546673725,
        4: -2.0008720582248625,
        5: -17.9589318631188,
        6: 27.94888452941996,
        7: -2.8589982771350235,
        8: -8.87285693353063,
        9: 12.360567175794303,
        10: 0.6433927460157636,
    },
]
_C = [
    0.0,
    0.05260015195876773,
    0.0789002279381516,
    0.1183503419072274,
    0.2816496580927726,
    0.3333333333333333,
    0.25,
    0.3076923076923077,
    0.6512820512820513,
    0.6,
    0.8571428571428571,
    1.0,
]
_B = [
    0.054293734116568765,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450312892752409,
    1.8915178993145003,
    -5.801203960010585,
    0.3111643669578199,
    -0.1521609496625161,
    0.20136540080403034,
    0.04471061572777259,
]
_E5 = [
    0.01312004499419488,
    0.0,
    0.0,
    0.0,
    0.0,
    -1.2251564463762044,
    -0.4957589496572502,
    1.6643771824549864,
    -0.35032884874997366,
    0.3341791187130175,
    0.08192320648511571,
    -0.022355307863886294,
    0.0,
]
_E3 = [
    -0.18980075407240762,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450312892752409,
    1.8915178993145003,
    -5.801203960010585,
    -0.4226823213237919,
    -0.1521609496625161,
    0.20136540080403034,
    0.02265179219836082,
    0.0,
]
#: the extra stages of the dense output: (c, {j: a_j})
_EXTRA = [
    (
        0.1,
        {
            0: 0.056167502283047954,
            6: 0.25350021021662483,
            7: -0.2462390374708025,
            8: -0.12419142326381637,
            9: 0.15329179827876568,
            10: 0.00820105229563469,
            11: 0.007567897660545699,
            12: -0.008298,
        },
    ),
    (
        0.2,
        {
            0: 0.03183464816350214,
            5: 0.028300909672366776,
            6: 0.053541988307438566,
            7: -0.05492374857139099,
            10: -0.00010834732869724932,
            11: 0.0003825710908356584,
            12: -0.00034046500868740456,
            13: 0.1413124436746325,
        },
    ),
    (
        0.7777777777777778,
        {
            0: -0.42889630158379194,
            5: -4.697621415361164,
            6: 7.683421196062599,
            7: 4.06898981839711,
            8: 0.3567271874552811,
            12: -0.0013990241651590145,
            13: 2.9475147891527724,
            14: -9.15095847217987,
        },
    ),
]
_D = [
    [
        -8.428938276109013,
        0.0,
        0.0,
        0.0,
        0.0,
        0.5667149535193777,
        -3.0689499459498917,
        2.38466765651207,
        2.117034582445028,
        -0.871391583777973,
        2.2404374302607883,
        0.6315787787694688,
        -0.08899033645133331,
        18.148505520854727,
        -9.194632392478356,
        -4.436036387594894,
    ],
    [
        10.427508642579134,
        0.0,
        0.0,
        0.0,
        0.0,
        242.28349177525817,
        165.20045171727028,
        -374.5467547226902,
        -22.113666853125306,
        7.733432668472264,
        -30.674084731089398,
        -9.332130526430229,
        15.697238121770845,
        -31.139403219565178,
        -9.35292435884448,
        35.81684148639408,
    ],
    [
        19.985053242002433,
        0.0,
        0.0,
        0.0,
        0.0,
        -387.0373087493518,
        -189.17813819516758,
        527.8081592054236,
        -11.57390253995963,
        6.8812326946963,
        -1.0006050966910838,
        0.7777137798053443,
        -2.778205752353508,
        -60.19669523126412,
        84.32040550667716,
        11.99229113618279,
    ],
    [
        -25.69393346270375,
        0.0,
        0.0,
        0.0,
        0.0,
        -154.18974869023643,
        -231.5293791760455,
        357.6391179106141,
        93.40532418362432,
        -37.45832313645163,
        104.0996495089623,
        29.8402934266605,
        -43.53345659001114,
        96.32455395918828,
        -39.17726167561544,
        -149.72683625798564,
    ],
]

N_STEP = 12  # the stages of a step; stage 12 is f at the step's end (the next step's first)
N_ALL = N_STEP + 1 + len(_EXTRA)


def _tableau():
    """``(A, b, c, e, e3, Pd)`` of the kernel's form: stage 12 is f at the step's end (its row of A is b).

    The dense output of DOP853 is ``y0 + x (F0 + (1-x) (F1 + x (F2 + (1-x) (F3
    + x (F4 + (1-x) (F5 + x F6))))))`` with ``F0 = h sum b_i K_i``, ``F1 = h K_0
    - F0``, ``F2 = 2 F0 - h (K_12 + K_0)`` and ``F3..F6 = h D K``: linear in
    the stages, so it is the kernel's ``y0 + h sum_i K_i sum_j Pd_ij x^(j+1)``
    once the nested products are expanded.
    """
    A = np.zeros((N_ALL, N_ALL))
    c = np.zeros(N_ALL)
    for i, row in enumerate(_A):
        for j, a in row.items():
            A[i, j] = a
    c[:12] = _C
    A[12, :12] = _B
    c[12] = 1.0
    for i, (ci, row) in enumerate(_EXTRA, start=N_STEP + 1):
        c[i] = ci
        for j, a in row.items():
            A[i, j] = a
    b = np.zeros(N_ALL)
    b[:12] = _B
    e = np.zeros(N_ALL)
    e[: len(_E5)] = _E5
    e3 = np.zeros(N_ALL)
    e3[: len(_E3)] = _E3
    # F_m = h sum_i W[m, i] K_i
    W = np.zeros((7, N_ALL))
    W[0] = b
    W[1] = -b
    W[1, 0] += 1.0
    W[2] = 2.0 * b
    W[2, 0] -= 1.0
    W[2, 12] -= 1.0
    W[3:] = np.array(_D)
    # the polynomial multiplying F_m: x, then alternately times (1 - x) and x
    x, one_minus_x = np.array([0.0, 1.0]), np.array([1.0, -1.0])
    polys = []
    p = x
    for m in range(7):
        polys.append(p)
        p = npoly.polymul(p, one_minus_x if m % 2 == 0 else x)
    Pd = np.zeros((N_ALL, 7))
    for m, pm in enumerate(polys):
        coef = np.zeros(8)
        coef[: len(pm)] = pm
        Pd += np.outer(W[m], coef[1:])
    return A, b, c, e, e3, Pd


@dataclass(frozen=True)
class Dop853(ExplicitRK):
    """Adaptive explicit RK 8(5,3) of Dormand and Prince (DOP853), for tight tolerances.

    ``rtol``, ``atol``: error tolerances per state component; ``max_step``:
    largest step (s); the excitation bounds it further.  Twelve stages a
    step and three more for the dense output: fewer, longer steps than
    :class:`~rockslide.integrate.solvers.Dopri5` where the motion is smooth.
    The default ``rtol`` is ten times tighter than Dopri5's: near a
    rocking threshold, where the outcome turns on a few impact times, the
    longer steps at 1e-9 classified some runs unlike a run at rtol 1e-12
    (for some 15 % more steps; single points next to a threshold still flip
    with any change of the last digits: the response there is chaotic, see
    ``docs/model.md``).  ``atol`` is ``rtol`` unless given (and
    :func:`dataclasses.replace` gives it: it passes the current one): the
    components of the state are of order one in SI units (m, rad, m/s,
    rad/s), and a smaller one makes the control chase each component
    through its zeros (theta' at every turning point).  At 1e-12 beside
    rtol 1e-10 one step in four was rejected on the ``housner-block``; the
    impact times of ``benchmarks/compare.py`` are 1.2e-10 s from a run at
    rtol 1e-12 with atol 1e-10 against 2e-11 s with 1e-12, both within the
    tolerance the study needs.
    """

    rtol: float = 1e-10
    atol: float | None = None  # type: ignore[assignment]
    max_step: float = math.inf

    name = "dop853"
    A, b, c, e, e3, Pd = _tableau()
    n_step = N_STEP
    error_order = 7
    adaptive = True

    def __post_init__(self):
        if self.atol is None:
            object.__setattr__(self, "atol", self.rtol)
        self.check_tolerances()
