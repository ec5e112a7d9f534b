"""Base excitations: the base acceleration ``a_b(t) = (a_X(t), a_Y(t))``.

Every excitation is callable, ``exc(t) -> (a_X, a_Y)`` (vectorised over
``t``), and packs itself for the compiled kernels as a :class:`Packed`
``(kind, par, tab, max_step, breaks)``:

* ``Sine``: ``a_X = A sin(2 pi f t + phase)``, optional vertical sine;
* ``Pulse``: the pulses of the rocking literature (one-sine, one-cosine,
  the cycloidal pulses of Zhang & Makris 2001, rectangular, Ricker), see
  ``docs/excitations.md``;
* ``Record``: sampled accelerations at given times, linear between samples,
  zero outside the record (a recorded ground motion);
* ``Callable``: any Python function of time, sampled on a fine grid at
  :func:`rockslide.simulate` time and then treated as a ``Record``.

``breaks`` are the times where the excitation is not smooth (record
samples, the end of a pulse): no integration step spans one, so a step is
never held to the smallest sample spacing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._jit import njit
from .errors import ParameterError, check_finite, check_nonnegative, check_positive

SINE = 0
RECORD = 1
PULSE = 2
# pulse shapes (par[0] of a PULSE)
P_SIN, P_COS, P_CYC_C, P_RECT, P_RICKER = range(5)


class Packed(NamedTuple):
    """An excitation as the kernels see it."""

    kind: int
    par: np.ndarray
    tab: np.ndarray
    max_step: float
    breaks: np.ndarray


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def exc_eval(t, kind, par, tab):
    """Base acceleration ``(a_X, a_Y)`` at time ``t`` from a packed excitation."""
    if kind == SINE:
        ax = par[0] * math.sin(2.0 * math.pi * par[1] * t + par[2])
        # (most sines are horizontal only: no sine to evaluate for a zero vertical amplitude)
        ay = 0.0 if par[3] == 0.0 else par[3] * math.sin(2.0 * math.pi * par[4] * t + par[5])
        return ax, ay
    if kind == PULSE:
        return pulse_eval(t, par), 0.0
    ts = tab[0]
    n = ts.shape[0]
    if t < ts[0] or t > ts[n - 1]:
        return 0.0, 0.0
    # the interval holding t: the last sample at or before it (the last interval for the end)
    if par[0] > 0.0:
        # uniform samples (par[0] = 1/dt): the index is at hand, checked against the times
        lo = min(max(int((t - ts[0]) * par[0]), 0), n - 2)
        while lo > 0 and ts[lo] > t:
            lo -= 1
        while lo < n - 2 and ts[lo + 1] <= t:
            lo += 1
    else:
        # bisection
        lo = 0
        hi = n - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ts[mid] <= t:
                lo = mid
            else:
                hi = mid
    hi = lo + 1
    w = (t - ts[lo]) / (ts[hi] - ts[lo])
    return (1.0 - w) * tab[1, lo] + w * tab[1, hi], (1.0 - w) * tab[2, lo] + w * tab[2, hi]


@njit(cache=True, _nrt=False, forceinline=True, python="apart")
def pulse_eval(t, par):
    """Horizontal acceleration of a packed pulse ``[shape, A, w, phi, t_end, t0]`` at ``t``."""
    shape = int(par[0])
    A = par[1]
    w = par[2]
    if t < 0.0 or t > par[4]:
        return 0.0
    if shape == P_SIN:
        return A * math.sin(w * t)
    if shape == P_COS:
        return A * math.cos(w * t)
    if shape == P_CYC_C:
        return A * math.cos(w * t + par[3])
    if shape == P_RECT:
        return A
    tau = math.pi * par[3] * (t - par[5])  # Ricker: par[3] is the peak frequency f
    return A * (1.0 - 2.0 * tau * tau) * math.exp(-tau * tau)


class Excitation:
    """Base class: a base acceleration as a function of time."""

    def pack(self, duration: float) -> Packed:
        """The excitation for the kernels over ``[0, duration]``."""
        raise TypeError(f"{type(self).__name__} cannot be packed")

    def __call__(self, t):
        kind, par, tab, _, _ = self.pack(float(np.max(t)) if np.size(t) else 0.0)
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
        # a step never spans more than 1/16 of a period, so that the sign tests of
        # the event functions see every excitation swing; a vertical sine of zero
        # amplitude does not vary, and its frequency holds no step
        fmax = max(self.frequency, self.vertical_frequency if self.vertical_amplitude != 0.0 else 0.0)
        return Packed(SINE, par, np.zeros((3, 1)), 1.0 / (16.0 * fmax), np.zeros(0))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        ax = self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase)
        ay = self.vertical_amplitude * np.sin(2 * np.pi * self.vertical_frequency * t + self.vertical_phase)
        return ax, ay


PULSE_KINDS = ("one-sine", "one-cosine", "cycloidal-a", "cycloidal-b", "cycloidal-c", "rectangular", "ricker")


def cycloidal_c_phase(n: int) -> float:
    """Phase ``phi`` of a type-C_n pulse: the ground comes back to rest where it started.

    With ``a = A cos(w t + phi)`` on ``0 <= t <= (n + 1/2 - phi/pi) T``, the
    velocity returns to zero at the end for any ``phi``; the displacement
    does when ``2 cos phi = sin phi ((2n + 1) pi - 2 phi)`` (bisection on
    ``(0, pi/2)``; ``phi = 0.0697 pi`` for C1, Zhang & Makris 2001).
    """
    f = lambda p: 2.0 * math.cos(p) - math.sin(p) * ((2 * n + 1) * math.pi - 2.0 * p)  # noqa: E731
    lo, hi = 1e-12, math.pi / 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Pulse(Excitation):
    """A horizontal acceleration pulse from t = 0 (formulas in ``docs/excitations.md``).

    ``kind``: ``one-sine`` (``A sin(2 pi f t)``, ``n`` cycles), ``one-cosine``
    (``A cos(2 pi f t)``, ``n`` cycles), ``cycloidal-a`` and ``cycloidal-b``
    (Zhang & Makris 2001: the one-sine and one-cosine pulses of one cycle),
    ``cycloidal-c`` (type C_n: ``A cos(2 pi f t + phi)`` over ``n + 1/2 -
    phi/pi`` cycles, the ground back at rest where it started),
    ``rectangular`` (``A`` for ``duration`` s) and ``ricker`` (peak
    frequency ``f``, centred at ``t0``, default ``1.5 / f``).  Zero after.
    """

    kind: str
    amplitude: float
    frequency: float = 1.0
    n: int = 1
    duration: float | None = None
    t0: float | None = None

    def __post_init__(self):
        if self.kind not in PULSE_KINDS:
            raise ParameterError("pulse", self.kind, "one of " + ", ".join(PULSE_KINDS))
        check_finite("amplitude", self.amplitude)
        if self.kind == "rectangular":
            if self.duration is None:
                raise ParameterError("duration", None, "the length of a rectangular pulse in s (> 0)")
            check_positive("duration", self.duration)
        else:
            check_positive("frequency", self.frequency)
        if not (isinstance(self.n, (int, np.integer)) and self.n >= 1):
            raise ParameterError("n", self.n, "a whole number of cycles >= 1")
        if self.t0 is not None:
            check_positive("t0", self.t0)

    @property
    def pga(self) -> float:
        """Peak acceleration (m/s^2)."""
        return abs(float(self.amplitude))

    @property
    def length(self) -> float:
        """Time at which the pulse ends (s)."""
        return float(self._par()[4])

    def _par(self) -> np.ndarray:
        A, f = float(self.amplitude), float(self.frequency)
        w = 2.0 * math.pi * f
        k = self.kind
        if k in ("one-sine", "cycloidal-a"):
            cycles = self.n if k == "one-sine" else 1
            return np.array([P_SIN, A, w, 0.0, cycles / f, 0.0])
        if k in ("one-cosine", "cycloidal-b"):
            cycles = self.n if k == "one-cosine" else 1
            return np.array([P_COS, A, w, 0.0, cycles / f, 0.0])
        if k == "cycloidal-c":
            phi = cycloidal_c_phase(self.n)
            return np.array([P_CYC_C, A, w, phi, (self.n + 0.5 - phi / math.pi) / f, 0.0])
        if k == "rectangular":
            assert self.duration is not None  # checked when made
            return np.array([P_RECT, A, 0.0, 0.0, float(self.duration), 0.0])
        t0 = 1.5 / f if self.t0 is None else float(self.t0)
        return np.array([P_RICKER, A, w, f, 2.0 * t0, t0])

    def pack(self, duration):
        par = self._par()
        scale = float(self.duration) if self.kind == "rectangular" else 1.0 / float(self.frequency)
        return Packed(PULSE, par, np.zeros((3, 1)), scale / 16.0, np.array([par[4]]))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        par = self._par()
        ax = np.array([pulse_eval(float(ti), par) for ti in t.ravel()]).reshape(t.shape)
        return ax, np.zeros_like(t)


@dataclass(frozen=True)
class Record(Excitation):
    """Sampled base acceleration: times ``t`` (s), ``ax`` and ``ay`` (m/s^2).

    Linear between samples, zero outside ``[t[0], t[-1]]``.  ``name``: where
    it came from (the file's name for :meth:`read`).
    """

    t: np.ndarray
    ax: np.ndarray
    ay: np.ndarray | None = None
    name: str = field(default="", compare=False)
    _tab: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float).ravel()
        ax = np.asarray(self.ax, dtype=float).ravel()
        ay = np.zeros_like(ax) if self.ay is None else np.asarray(self.ay, dtype=float).ravel()
        if t.size < 2:
            raise ParameterError("t", t.size, "at least 2 samples")
        if ax.shape != t.shape or ay.shape != t.shape:
            raise ParameterError("ax/ay", f"{ax.size}/{ay.size} samples", f"as many samples as t ({t.size})")
        for name, arr in (("t", t), ("ax", ax), ("ay", ay)):
            if not np.all(np.isfinite(arr)):
                raise ParameterError(name, "non-finite samples", "finite values")
        if not np.all(np.diff(t) > 0):
            raise ParameterError("t", "not strictly increasing", "strictly increasing sample times")
        object.__setattr__(self, "_tab", np.vstack([t, ax, ay]))

    @classmethod
    def uniform(cls, dt: float, ax, ay=None, t0: float = 0.0, name: str = "") -> Record:
        """A record sampled every ``dt`` seconds from ``t0``."""
        check_positive("dt", dt)
        ax = np.asarray(ax, dtype=float).ravel()
        return cls(t0 + dt * np.arange(ax.size), ax, ay, name=name)

    @classmethod
    def read(cls, path, units=None, dt=None, fmt=None, vertical=None, vertical_units=None, baseline=None) -> Record:
        """A ground motion from a file (PEER ``.AT2``, two-column or one-column text).

        ``units``: ``g`` (default for ``.AT2``), ``m/s2`` (default otherwise)
        or ``cm/s2``; ``dt``: sample spacing of a one-column file;
        ``vertical``: a second file with the vertical component (its units
        ``vertical_units``, default as ``units``), interpolated onto the
        horizontal's times; ``baseline``: a polynomial order for
        :meth:`baseline_corrected`.
        """
        from .io.records import read_record

        t, ax, name = read_record(path, units=units, dt=dt, fmt=fmt)
        ay = None
        if vertical is not None:
            tv, av, _ = read_record(vertical, units=units if vertical_units is None else vertical_units, dt=dt)
            if not (np.all(np.isfinite(tv)) and np.all(np.isfinite(av))):
                raise ParameterError(f"record {vertical}", "non-finite samples", "finite times and values")
            ay = np.interp(t, tv, av, left=0.0, right=0.0)
        try:
            rec = cls(t, ax, ay, name=name)
        except ParameterError as exc:
            # the samples' own checks, named by the file they came from
            raise ParameterError(f"record {path}: {exc.name}", exc.value, exc.allowed) from None
        return rec if baseline is None else rec.baseline_corrected(baseline)

    def scaled(self, factor: float | None = None, pga: float | None = None) -> Record:
        """The record times ``factor``, or scaled so that its horizontal peak is ``pga`` (m/s^2)."""
        if (factor is None) == (pga is None):
            raise ParameterError("scaled", (factor, pga), "exactly one of factor or pga")
        if pga is not None:
            if self.pga == 0.0:
                raise ParameterError("pga", pga, "a record with a non-zero peak to scale")
            factor = check_nonnegative("pga", pga) / self.pga
        factor = check_finite("factor", factor)
        return Record(self._tab[0], factor * self._tab[1], factor * self._tab[2], name=self.name)

    def baseline_corrected(self, order: int = 1) -> Record:
        """The record with the drift of its ground velocity removed.

        A polynomial of degree ``order`` is fitted by least squares to the
        velocity (trapezoidal integral of the acceleration) and its
        derivative taken off the acceleration, so that the corrected
        velocity has no trend of that degree.
        """
        if not (isinstance(order, (int, np.integer)) and 1 <= order <= 6):
            raise ParameterError("baseline", order, "a polynomial order from 1 to 6")
        t = self._tab[0]
        out = []
        for a in (self._tab[1], self._tab[2]):
            v = _cumtrapz(a, t)
            coef = np.polynomial.polynomial.polyfit(t - t[0], v, order)
            drift = np.polynomial.polynomial.polyval(t - t[0], np.polynomial.polynomial.polyder(coef))
            out.append(a - drift)
        return Record(t, out[0], out[1], name=self.name)

    @property
    def pga(self) -> float:
        """Peak horizontal ground acceleration (m/s^2)."""
        return float(np.max(np.abs(self._tab[1])))

    @property
    def pgv(self) -> float:
        """Peak horizontal ground velocity (m/s), from the trapezoidal integral."""
        return float(np.max(np.abs(_cumtrapz(self._tab[1], self._tab[0]))))

    @property
    def duration(self) -> float:
        """Length of the record (s)."""
        return float(self._tab[0][-1] - self._tab[0][0])

    def pack(self, duration):
        # every sample is a breakpoint: no step spans one, none is held to the smallest spacing
        return Packed(RECORD, record_par(self._tab[0]), self._tab, math.inf, self._tab[0].copy())


def record_par(t: np.ndarray) -> np.ndarray:
    """``par`` of a packed record: ``par[0] = 1/dt`` where the samples are uniform (0 otherwise)."""
    par = np.zeros(6)
    dt = np.diff(t)
    if dt.size and np.all(np.abs(dt - dt.mean()) <= 1e-9 * dt.mean()):
        par[0] = 1.0 / dt.mean()
    return par


def _cumtrapz(a, t):
    out = np.zeros_like(a)
    out[1:] = np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))
    return out


#: samples of a Callable over a run at most (1.2 GB of table)
MAX_SAMPLES = 50_000_000
#: a sample of a Callable is a breakpoint where the slope jumps by more than this
#: fraction of the peak acceleration per sample spacing
KINK_TOL = 1e-3


def _time_scales(t, components, dt):
    """Breakpoints (the real kinks) and the largest step of a sampled function of time."""
    kinks = np.zeros(t.size, dtype=bool)
    shortest = math.inf
    for a in components:
        peak = float(np.max(np.abs(a))) if a.size else 0.0
        if peak == 0.0:
            continue
        slope = np.diff(a) / np.diff(t)
        kinks[1:-1] |= np.abs(np.diff(slope)) * dt > KINK_TOL * peak
        # extrema: where a slope that moves the value (beyond round-off) changes sign
        moving = np.abs(slope) * dt > 1e-12 * peak
        sign = np.sign(slope[moving])
        turns = t[1:][moving][1:][sign[1:] != sign[:-1]]
        if turns.size >= 2:
            shortest = min(shortest, float(np.min(np.diff(turns))))
    max_step = math.inf if not math.isfinite(shortest) else max(shortest / 8.0, dt)
    return t[kinks], max_step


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
        """Sampled every ``dt`` and interpolated linearly; the steps follow what the function does.

        A sampled function has a kink at every sample, but those of a smooth
        function are artefacts of the sampling: only the samples where the
        slope jumps by more than ``KINK_TOL`` of the peak per sample are
        breakpoints (the jumps of a pulse, say), and a step spans at most
        1/8 of the shortest interval between two extrema (1/16 of a sine's
        period, as :class:`Sine` has), never less than ``dt``.
        """
        if duration / self.dt > MAX_SAMPLES:
            raise ParameterError(
                "dt", self.dt, f"a sampling step giving at most {MAX_SAMPLES:,} samples over {duration:g} s "
                f"(at least {duration / MAX_SAMPLES:.3g} s)",
            )  # fmt: skip
        n = max(2, int(math.ceil(duration / self.dt)) + 2)
        t = self.dt * np.arange(n)
        ax, ay = self._sample(t)
        packed = Record(t, ax, ay).pack(duration)
        breaks, max_step = _time_scales(t, (ax, ay), self.dt)
        return packed._replace(max_step=max_step, breaks=breaks)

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
