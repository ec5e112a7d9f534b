"""Base excitations: the base acceleration ``a_b(t) = (a_X(t), a_Y(t))``.

Every excitation is callable, ``exc(t) -> (a_X, a_Y)`` (vectorised over
``t``), and packs itself for the compiled kernels as ``(kind, par, tab)``:

* ``Sine``: ``a_X = A sin(2 pi f t + phase)``, optional vertical sine;
* ``Record``: sampled accelerations at given times, linear between samples,
  zero outside the record (a recorded ground motion);
* ``Callable``: any Python function of time, sampled on a fine grid at
  :func:`rockslide.simulate` time and then treated as a ``Record``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .errors import ParameterError, check_finite, check_positive

SINE = 0
RECORD = 1


@njit(cache=True)
def exc_eval(t, kind, par, tab):
    """Base acceleration ``(a_X, a_Y)`` at time ``t`` from a packed excitation."""
    if kind == SINE:
        ax = par[0] * math.sin(2.0 * math.pi * par[1] * t + par[2])
        ay = par[3] * math.sin(2.0 * math.pi * par[4] * t + par[5])
        return ax, ay
    ts = tab[0]
    n = ts.shape[0]
    if t < ts[0] or t > ts[n - 1]:
        return 0.0, 0.0
    # bisection for the interval holding t
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ts[mid] <= t:
            lo = mid
        else:
            hi = mid
    w = (t - ts[lo]) / (ts[hi] - ts[lo])
    return (1.0 - w) * tab[1, lo] + w * tab[1, hi], (1.0 - w) * tab[2, lo] + w * tab[2, hi]


class Excitation:
    """Base class: a base acceleration as a function of time."""

    def pack(self, duration: float):
        """``(kind, par, tab, max_step)`` for the kernels."""
        raise TypeError(f"{type(self).__name__} cannot be packed")

    def __call__(self, t):
        kind, par, tab, _ = self.pack(float(np.max(t)) if np.size(t) else 0.0)
        t = np.asarray(t, dtype=float)
        out = np.array([exc_eval(float(ti), kind, par, tab) for ti in t.ravel()])
        if out.size == 0:
            out = np.zeros((0, 2))
        return out[:, 0].reshape(t.shape), out[:, 1].reshape(t.shape)


@dataclass(frozen=True)
class Sine(Excitation):
    """Horizontal sine ``A sin(2 pi f t + phase)`` (m/s^2, Hz, rad), from t = 0.

    ``vertical_amplitude``/``vertical_frequency``/``vertical_phase`` add a
    vertical sine of the same form.
    """

    amplitude: float
    frequency: float
    phase: float = 0.0
    vertical_amplitude: float = 0.0
    vertical_frequency: float = 0.0
    vertical_phase: float = 0.0

    def __post_init__(self):
        check_finite("amplitude", self.amplitude)
        check_positive("frequency", self.frequency)
        check_finite("phase", self.phase)
        check_finite("vertical_amplitude", self.vertical_amplitude)
        if self.vertical_amplitude != 0.0:
            check_positive("vertical_frequency", self.vertical_frequency)
        check_finite("vertical_phase", self.vertical_phase)

    def pack(self, duration):
        par = np.array(
            [
                self.amplitude,
                self.frequency,
                self.phase,
                self.vertical_amplitude,
                self.vertical_frequency,
                self.vertical_phase,
            ]
        )
        fmax = max(self.frequency, self.vertical_frequency)
        # a step never spans more than 1/16 of a period, so that the sign
        # tests of the event functions see every excitation swing
        return SINE, par, np.zeros((3, 1)), 1.0 / (16.0 * fmax)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        ax = self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase)
        ay = self.vertical_amplitude * np.sin(2 * np.pi * self.vertical_frequency * t + self.vertical_phase)
        return ax, ay


@dataclass(frozen=True)
class Record(Excitation):
    """Sampled base acceleration: times ``t`` (s), ``ax`` and ``ay`` (m/s^2).

    Linear between samples, zero outside ``[t[0], t[-1]]``.
    """

    t: np.ndarray
    ax: np.ndarray
    ay: np.ndarray | None = None
    _tab: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float).ravel()
        ax = np.asarray(self.ax, dtype=float).ravel()
        ay = np.zeros_like(ax) if self.ay is None else np.asarray(self.ay, dtype=float).ravel()
        if t.size < 2:
            raise ParameterError("t", t.size, "at least 2 samples")
        if ax.shape != t.shape or ay.shape != t.shape:
            raise ParameterError(
                "ax/ay", f"{ax.size}/{ay.size} samples", f"as many samples as t ({t.size})"
            )
        for name, arr in (("t", t), ("ax", ax), ("ay", ay)):
            if not np.all(np.isfinite(arr)):
                raise ParameterError(name, "non-finite samples", "finite values")
        if not np.all(np.diff(t) > 0):
            raise ParameterError("t", "not strictly increasing", "strictly increasing sample times")
        object.__setattr__(self, "_tab", np.vstack([t, ax, ay]))

    @classmethod
    def uniform(cls, dt: float, ax, ay=None, t0: float = 0.0) -> "Record":
        """A record sampled every ``dt`` seconds from ``t0``."""
        check_positive("dt", dt)
        ax = np.asarray(ax, dtype=float).ravel()
        return cls(t0 + dt * np.arange(ax.size), ax, ay)

    def pack(self, duration):
        dtmin = float(np.min(np.diff(self._tab[0])))
        return RECORD, np.zeros(6), self._tab, dtmin


@dataclass(frozen=True)
class Callable(Excitation):
    """Any function ``func(t) -> a_X`` or ``-> (a_X, a_Y)`` of time.

    The function is sampled every ``dt`` seconds over the run (vectorised
    call when it accepts arrays) and interpolated linearly; the
    interpolation error is ``dt^2/8 max|a''|``, below 1e-7 of the amplitude
    for a 1 Hz sine at the default ``dt = 1e-4`` s.
    """

    func: object
    dt: float = 1e-4

    def __post_init__(self):
        if not callable(self.func):
            raise ParameterError("func", repr(self.func), "a callable of time")
        check_positive("dt", self.dt)

    def _sample(self, t):
        try:
            out = self.func(t)
        except Exception:  # scalar-only function: call it point by point
            out = [self.func(float(ti)) for ti in t]
            if np.ndim(out[0]) == 0:
                out = np.asarray(out, dtype=float)
            else:
                out = tuple(np.asarray(v, dtype=float) for v in zip(*out, strict=True))
        if isinstance(out, tuple):
            ax, ay = (np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in out)
        else:
            ax = np.broadcast_to(np.asarray(out, dtype=float), t.shape)
            ay = np.zeros_like(t)
        return np.array(ax), np.array(ay)

    def pack(self, duration):
        n = max(2, int(math.ceil(duration / self.dt)) + 2)
        t = self.dt * np.arange(n)
        ax, ay = self._sample(t)
        return Record(t, ax, ay).pack(duration)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        ax, ay = self._sample(t.ravel())
        return ax.reshape(t.shape), ay.reshape(t.shape)


def as_excitation(exc) -> Excitation:
    """Accept an :class:`Excitation` or a plain callable of time."""
    if isinstance(exc, Excitation):
        return exc
    if callable(exc):
        return Callable(exc)
    raise ParameterError("excitation", repr(exc), "a Sine, Record, Callable or a function of time")
