"""Fragility: the probability of an outcome against ground-motion intensity.

A suite of records is run at intensity levels ``x_j`` (PGA in m/s^2, or a
scale factor); ``z_j`` of the ``n_j`` runs at level j show the outcome.
A lognormal fragility

    P(outcome | x) = Phi( ln(x / theta) / beta )

is fitted by maximum likelihood on the binomial counts (Baker 2015,
"Efficient analytical fragility function fitting using dynamic structural
analysis", Earthquake Spectra 31(1)):

    max over (theta, beta) of  sum_j [ z_j ln p_j + (n_j - z_j) ln(1 - p_j) ]

``theta`` is the median, ``beta`` the dispersion.  The band is a
bootstrap of the counts: at each level ``z*_j ~ Binomial(n_j, z_j/n_j)``,
refitted, and the 5th and 95th percentiles of the curves taken.

Outcomes: ``overturned`` (default), ``rocked``, ``theta:R`` (max |theta|
at least R times the tipping angle alpha), ``slide:D`` (slid at least D m).
Failed runs are counted apart and left out of the fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError, check_positive
from .sweep.suite import SuiteSpec, record_files, run_suite, suite_key

__all__ = ["FragilityFit", "fit_lognormal", "outcome_of", "parse_outcome", "run_fragility"]


def parse_outcome(text: str):
    """``(kind, value)`` of an outcome name."""
    t = str(text).strip().lower()
    if t in ("overturned", "rocked"):
        return t, None
    for kind in ("theta", "slide"):
        if t.startswith(kind + ":"):
            try:
                return kind, check_positive("outcome", float(t.partition(":")[2]))
            except (ValueError, ParameterError):
                break
    raise ParameterError("outcome", text, "overturned, rocked, theta:RATIO (of the tipping angle) or slide:METRES")


def outcome_of(row: dict, outcome) -> bool | None:
    """Whether a run shows the outcome (``None`` for a failed run)."""
    if row.get("status") == "failed":
        return None
    kind, value = parse_outcome(outcome) if isinstance(outcome, str) else outcome
    if kind == "overturned":
        return bool(row["overturned"])
    if kind == "rocked":
        return bool(row["rocked"])
    if kind == "theta":
        return bool(row["overturned"]) or float(row["max_abs_theta"]) >= value * float(row["alpha"])
    return float(row["slip_distance"]) >= value


def _loglik(params, x, n, z):
    from scipy.special import ndtr

    ln_theta, ln_beta = params
    p = ndtr((np.log(x) - ln_theta) / math.exp(ln_beta))
    p = np.clip(p, 1e-300, 1.0 - 1e-16)
    return -float(np.sum(z * np.log(p) + (n - z) * np.log1p(-p)))


def fit_lognormal(levels, n, z) -> tuple[float, float]:
    """Maximum-likelihood ``(median, dispersion)`` of a lognormal fragility from binomial counts."""
    from scipy.optimize import minimize

    x = np.asarray(levels, dtype=float)
    n = np.asarray(n, dtype=float)
    z = np.asarray(z, dtype=float)
    if x.size < 2 or not np.all(x > 0):
        raise ParameterError("levels", x.tolist(), "at least two intensity levels > 0")
    frac = np.divide(z, n, out=np.zeros_like(z), where=n > 0)
    if np.all(frac == 0.0) or np.all(frac[n > 0] == 1.0):
        raise ParameterError("outcomes", "all runs alike", "some runs with and some without the outcome to fit a curve")
    # start: the level nearest half exceedance, a moderate dispersion
    start = np.array([math.log(x[int(np.argmin(np.abs(frac - 0.5)))]), math.log(0.4)])
    # bounded: perfectly separated counts would drive the dispersion to zero
    bounds = [(math.log(x.min() / 100.0), math.log(x.max() * 100.0)), (math.log(1e-3), math.log(5.0))]
    best = None
    for s0 in (start, start + np.array([0.0, 0.7]), start - np.array([0.0, 0.7])):
        r = minimize(_loglik, s0, args=(x, n, z), method="Nelder-Mead", bounds=bounds,
                     options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})  # fmt: skip
        if best is None or r.fun < best.fun:
            best = r
    assert best is not None
    return math.exp(best.x[0]), math.exp(best.x[1])


@dataclass
class FragilityFit:
    """A fitted lognormal fragility and its data."""

    median: float
    dispersion: float
    levels: np.ndarray
    n: np.ndarray
    z: np.ndarray
    n_failed: np.ndarray
    measure: str = "pga"
    outcome: str = "overturned"
    band: dict = field(default_factory=dict)

    @property
    def fractions(self) -> np.ndarray:
        return np.divide(self.z, self.n, out=np.full(self.z.shape, np.nan), where=self.n > 0)

    def probability(self, x):
        from scipy.special import ndtr

        return ndtr(np.log(np.asarray(x, dtype=float) / self.median) / self.dispersion)

    def as_dict(self) -> dict:
        return {
            "median": self.median, "dispersion": self.dispersion, "measure": self.measure, "outcome": self.outcome,
            "n_runs": int(self.n.sum() + self.n_failed.sum()), "n_failed": int(self.n_failed.sum()),
            "levels": [
                {"level": float(x), "n": int(k), "exceeded": int(e), "fraction": (float(f) if np.isfinite(f) else None),
                 "failed": int(nf)}
                for x, k, e, f, nf in zip(self.levels, self.n, self.z, self.fractions, self.n_failed, strict=True)
            ],
            "band": {k: [float(v) for v in vals] for k, vals in self.band.items()},
        }  # fmt: skip


def fit_runs(rows, levels, outcome="overturned", measure="pga", n_boot=400, seed=0) -> FragilityFit:
    """Counts per level from suite rows, the maximum-likelihood fit and a bootstrap band."""
    oc = parse_outcome(outcome)
    levels = np.asarray(sorted(set(float(v) for v in levels)))
    n = np.zeros(levels.size)
    z = np.zeros(levels.size)
    nf = np.zeros(levels.size)
    idx = {round(v, 9): i for i, v in enumerate(levels)}
    for r in rows:
        i = idx[round(float(r["level"]), 9)]
        hit = outcome_of(r, oc)
        if hit is None:
            nf[i] += 1
        else:
            n[i] += 1
            z[i] += hit
    median, beta = fit_lognormal(levels, n, z)
    fit = FragilityFit(median, beta, levels, n, z, nf, measure, outcome)
    if n_boot:
        rng = np.random.default_rng(seed)
        grid = np.geomspace(levels[0] / 2, levels[-1] * 2, 60)
        curves, meds, betas = [], [], []
        p = fit.fractions
        for _ in range(n_boot):
            zs = rng.binomial(n.astype(int), np.nan_to_num(p))
            try:
                m, b = fit_lognormal(levels, n, zs)
            except ParameterError:
                continue
            meds.append(m)
            betas.append(b)
            curves.append(FragilityFit(m, b, levels, n, zs, nf).probability(grid))
        if curves:
            c = np.array(curves)
            fit.band = {
                "x": grid.tolist(), "p05": np.percentile(c, 5, axis=0).tolist(), "p95": np.percentile(c, 95, axis=0).tolist(),
                "median_p05_p95": [float(np.percentile(meds, 5)), float(np.percentile(meds, 95))],
                "dispersion_p05_p95": [float(np.percentile(betas, 5)), float(np.percentile(betas, 95))],
            }  # fmt: skip
    return fit


def run_fragility(
    preset: str, records, levels, measure="pga", slide=True, overrides=None, duration=None, units=None,
    outcome="overturned", out=None, scheduler=None, workers=None, overwrite=False, progress=None, n_boot=400,
):  # fmt: skip
    """Run a record suite at every level, appending each run to ``out``; returns ``(fit, runs DataFrame)``.

    ``records``: files or folders; ``levels``: PGA values (m/s^2) or scale
    factors (``measure="scale"``).  Started again with the same inputs on
    the same ``out``, only the missing runs are made.
    """
    from .study import run_stored

    parse_outcome(outcome)
    spec = SuiteSpec(preset, bool(slide), dict(overrides or {}), tuple(record_files(records)),
                     tuple(float(v) for v in levels), measure, duration, units)  # fmt: skip
    from .model import preset as make_preset

    make_preset(preset, slide=slide, **(overrides or {}))  # bad parameters fail here, before any run
    result = run_stored(
        spec.inputs(), out, ("record", "level"), lambda r: suite_key(r["record"], r["level"]),
        lambda *a: run_suite(spec, *a), scheduler, workers, overwrite, progress, "fragility",
    )  # fmt: skip
    fit = fit_runs(result.rows, spec.levels, outcome, measure, n_boot=n_boot)
    return fit, result.dataframe()
