"""Rocking spectra: overturning of a body under a pulse in the literature's dimensionless axes.

For a body rocking on a corner at distance ``R`` from G with pivot inertia
``I_O = I + M R^2`` the frequency parameter is ``p = sqrt(M g R / I_O)``
(``sqrt(3 g / (4 R))`` for a uniform block) and ``alpha`` is the tipping
angle.  A pulse of acceleration amplitude ``a_p`` and circular frequency
``w_p`` is placed at ``(w_p / p, a_p / (g tan alpha))`` (Zhang & Makris
2001).  Runs use the ``fall`` overturning criterion: the body may pass its
static limit and come back.  Each point is classed ``none`` (no
overturning), ``mode1`` (overturned without an impact) or ``mode2``
(overturned after at least one impact); points that do not overturn above
the first overturning amplitude of their frequency ratio form the safe
region.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from .._version import __version__
from ..errors import ParameterError, check_positive
from .grid import axis, key

SPECTRUM_CLASSES = ("none", "mode1", "mode2")


def rocking_parameters(model) -> tuple[float, float]:
    """``(p, alpha)`` of a model seated on its base: the frequency parameter and tipping angle."""
    from ..contact.geometry import body_point, closest_contact

    _, S = model.pack()
    X0, Y0 = model.rest
    best: tuple[float, float] | None = None
    for k in range(len(model.sites)):
        _, s1, _, _, _ = closest_contact(S[k, 0], X0, Y0, 0.0)
        px, py, _, _ = body_point(S[k, 0], X0, Y0, 0.0, s1)
        alpha = math.atan2(abs(px - X0), Y0 - py)
        R = math.hypot(px - X0, py - Y0)
        if best is None or alpha < best[1]:
            best = (R, alpha)
    assert best is not None  # a model has sites
    R, alpha = best
    M, I = model.body.M, model.body.I
    return math.sqrt(M * model.g * R / (I + M * R * R)), alpha


@dataclass(frozen=True)
class SpectrumSpec:
    """A pulse spectrum: frequency ratios ``w_p / p`` times amplitude ratios ``a_p / (g tan alpha)``."""

    preset: str = "housner-block"
    slide: bool = True
    overrides: dict = field(default_factory=dict)
    pulse: str = "one-sine"
    ratios: tuple = axis(1.0, 10.0, 0.5, "ratio")
    amplitudes: tuple = axis(1.0, 10.0, 0.25, "amplitude")
    free_time: float = 20.0  # after the pulse, in units of 1/p

    def __post_init__(self):
        from ..excitation import PULSE_KINDS

        if self.pulse not in PULSE_KINDS or self.pulse in ("rectangular", "ricker"):
            raise ParameterError("--pulse", self.pulse, "one-sine, one-cosine, cycloidal-a, cycloidal-b or cycloidal-c")
        check_positive("free_time", self.free_time)
        for v in self.ratios:
            check_positive("ratio", v)
        for v in self.amplitudes:
            check_positive("amplitude", v)

    def inputs(self) -> dict:
        return {"kind": "spectrum", "preset": self.preset, "slide": self.slide, "overrides": dict(self.overrides),
                "pulse": self.pulse, "free_time": self.free_time}  # fmt: skip

    def tasks(self) -> list[tuple]:
        return [(self.preset, self.slide, dict(self.overrides), self.pulse, r, a, self.free_time)
                for r in self.ratios for a in self.amplitudes]  # fmt: skip


def run_spectrum_point(task: tuple) -> dict:
    """One pulse run of a spectrum (exception-safe)."""
    from ..excitation import Pulse
    from ..integrate import simulate
    from ..model import preset

    name, slide, overrides, kind, ratio, amp, free_time = task
    row = {"ratio": ratio, "amplitude": amp}
    t0 = time.perf_counter()
    try:
        model = preset(name, slide=slide, **(overrides | {"overturn": "fall"}))
        p, alpha = rocking_parameters(model)
        pulse = Pulse(kind, amp * model.g * math.tan(alpha), ratio * p / (2 * math.pi))
        res = simulate(model, pulse, pulse.length + free_time / p, save_dt=-1.0)
        s = res.summary()
        impacts_before = sum(1 for e in s["events"] if e["kind"] == "impact" and (s["t_overturn"] is None or e["t"] < s["t_overturn"]))
        row.update({
            "status": res.status, "message": res.message, "overturned": s["overturned"], "t_overturn": s["t_overturn"],
            "n_impacts": impacts_before, "max_abs_theta": s["max_abs_theta"], "p": p, "alpha": alpha,
            "a_p": pulse.amplitude, "f_p": pulse.frequency,
        })  # fmt: skip
        row["class"] = "failed" if res.status == "failed" else ("none" if not s["overturned"] else ("mode2" if impacts_before else "mode1"))
    except Exception as exc:
        row.update({"status": "failed", "message": f"{type(exc).__name__}: {exc}", "class": "failed"})
    row["version"] = __version__
    row["wall_time"] = time.perf_counter() - t0
    return row


@dataclass
class SpectrumResult:
    spec: SpectrumSpec
    rows: list

    def dataframe(self):
        import pandas as pd

        return pd.DataFrame(self.rows)

    def minimum_overturning(self) -> dict:
        """Per frequency ratio, the smallest amplitude ratio that overturns (``None`` if none)."""
        out = {}
        for r in self.spec.ratios:
            amps = sorted(row["amplitude"] for row in self.rows if row["ratio"] == r and row["class"] in ("mode1", "mode2"))
            out[r] = amps[0] if amps else None
        return out

    def safe(self) -> list[tuple[float, float]]:
        """Points that do not overturn above the first overturning amplitude of their ratio."""
        first = self.minimum_overturning()
        return [(row["ratio"], row["amplitude"]) for row in self.rows
                if first[row["ratio"]] is not None and row["amplitude"] > first[row["ratio"]] and row["class"] == "none"]  # fmt: skip

    def to_json(self) -> dict:
        first = self.minimum_overturning()
        counts = {c: sum(1 for r in self.rows if r["class"] == c) for c in (*SPECTRUM_CLASSES, "failed")}
        return {"pulse": self.spec.pulse, "minimum_overturning": [{"ratio": r, "amplitude": a} for r, a in first.items()],
                "n_safe": len(self.safe()), "counts": counts, "n_runs": len(self.rows)}  # fmt: skip


def run_spectrum(spec: SpectrumSpec, executor, cache=None, on_result=None, add_total=None) -> SpectrumResult:
    """Every point of the spectrum: those in ``cache`` are reused, the others run."""
    from .executors import run_missing

    rows = run_missing(spec.tasks(), lambda t: key(t[4], t[5]), run_spectrum_point, executor, cache, on_result, add_total)
    rows.sort(key=lambda r: (r["ratio"], r["amplitude"]))
    return SpectrumResult(spec, rows)
