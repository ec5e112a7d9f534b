"""The solver protocol: an explicit Runge-Kutta tableau and its settings.

A solver is a small frozen object: its class holds the tableau, its fields
the settings.  The stepping loop is shared
(:func:`rockslide.integrate.kernel.advance`), so a new explicit method is a
new file with a tableau.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError, check_positive
from ..kernel import Control, Tableau, pad_dense

#: the smallest step (s): below it an adaptive step has failed
H_MIN = 1e-14
#: the most interior event samples a step may have
N_SUB_MAX = 64


#: the attributes that make a tableau, and the kernels' tableau of each solver class (with
#: the attributes it was made from)
_TABLEAU_ATTRS = ("A", "b", "c", "e", "e3", "Pd", "n_step")
_TABLEAUS: dict[type, tuple[tuple, Tableau]] = {}


class ExplicitRK:
    """Explicit Runge-Kutta method given by its tableau.

    Class attributes: ``A, b, c`` (Butcher tableau, explicit: ``c[0] = 0``
    and ``A`` strictly lower triangular), ``e`` (error weights
    ``b - b_hat``, zeros for a fixed-step method), ``e3`` (the weights of
    a second, lower-order estimate that DOP853 combines with the first;
    zeros: none), ``Pd`` (dense output:
    ``y(t0 + x h) = y0 + h sum_i K_i sum_j Pd[i, j] x^(j+1)``),
    ``n_step`` (the stages a step needs; the rest serve the dense output
    and are evaluated once a step is accepted; ``None``: all; where the
    first of the rest is f at the step's end, it is the rates the end's
    event sample evaluates) and
    ``error_order`` (order of the embedded estimate).
    """

    name = "explicit-rk"
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    e: np.ndarray
    Pd: np.ndarray
    e3: np.ndarray | None = None
    n_step: int | None = None
    error_order = 0
    #: event functions are sampled at this many interior points of a step (0 .. N_SUB_MAX)
    n_sub = 4

    adaptive = False
    rtol = 0.0
    atol = 0.0
    dt = 0.0
    max_step = math.inf

    def tableau(self) -> Tableau:
        """The kernel's :class:`~rockslide.integrate.kernel.Tableau`.

        Kept per class with the attribute objects it was made from, and made
        anew when an instance's differ (the kernels only read it).
        """
        mine = self.__dict__.get("_tableau")
        if mine is not None:
            return mine
        attrs = tuple(getattr(self, a) for a in _TABLEAU_ATTRS)
        cached = _TABLEAUS.get(type(self))
        if cached is None or not all(u is v for u, v in zip(cached[0], attrs, strict=True)):
            cached = _TABLEAUS[type(self)] = (attrs, self._make_tableau())
        # an instance's tableau attributes do not change (solvers are frozen): kept on it too
        object.__setattr__(self, "_tableau", cached[1])
        return cached[1]

    def _make_tableau(self) -> Tableau:
        ns = len(self.b)
        e3 = np.zeros(ns) if self.e3 is None else self.e3
        n_step = ns if self.n_step is None else int(self.n_step)
        return Tableau(self.A, self.b, self.c, self.e, e3, pad_dense(self.Pd), n_step, self._end_stage(n_step))

    def _end_stage(self, n_step: int) -> bool:
        """Whether the first dense-output stage (``n_step``) is f at the step's end: ``c = 1``
        and its row of ``A`` is ``b`` (then the kernel takes it from the end's event sample, at
        the projected state, instead of evaluating it again)."""
        ns = len(self.b)
        if n_step >= ns or self.c[n_step] != 1.0:
            return False
        b = np.asarray(self.b, dtype=float)
        return bool(np.all(b[n_step:] == 0.0) and np.array_equal(np.asarray(self.A)[n_step], b))

    def control(self, excitation_step: float) -> Control:
        """The kernel's step control for an excitation's step bound."""
        if not (isinstance(self.n_sub, int) and 0 <= self.n_sub <= N_SUB_MAX):
            # (the compiled loop's work arrays, on its stack, are sized by it)
            raise ParameterError("n_sub", self.n_sub, f"an integer from 0 to {N_SUB_MAX}")
        return Control(
            bool(self.adaptive), float(self.rtol), float(self.atol), self.step_bound(excitation_step), H_MIN, int(self.n_sub),
            float(self.error_order), np.array([math.inf]),
        )  # fmt: skip

    def step_bound(self, excitation_step: float) -> float:
        """The largest step under an excitation's step bound (``Control.max_step``)."""
        return float(min(self.max_step, excitation_step)) if self.adaptive else math.inf

    def check_tolerances(self) -> None:
        """Refuse the settings of an adaptive method that no run can use."""
        if not (check_positive("rtol", self.rtol) < 1e-2):
            raise ParameterError("rtol", self.rtol, "a relative tolerance in (0, 0.01)")
        check_positive("atol", self.atol)
        if not (self.max_step > 0):
            raise ParameterError("max_step", self.max_step, "a number > 0")

    def first_step(self) -> float:
        return self.dt if not self.adaptive else 1e-4
