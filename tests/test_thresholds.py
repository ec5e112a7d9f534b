"""Thresholds that say what the runs showed.

The map's search is checked on outcomes laid down by hand (an executor that
returns a prescribed class for each amplitude instead of running the
body): where the outcome is not monotone in the amplitude, the threshold
must be the lowest amplitude at which the class was seen when its grid
interval is scanned at the tolerance step, the mixed band must run from
there to the last change of class, and failed runs are no class.
"""

import pytest

from rockslide.sweep import SweepSpec, axis, frequency_amplitude_map
from rockslide.sweep.grid import mixed_band, scan_points

TOL = 0.01


class Prescribed:
    """An executor whose runs have the class ``outcome(f, a)``."""

    def __init__(self, outcome):
        self.outcome = outcome
        self.runs = []

    def map_unordered(self, fn, tasks):
        # a map's tasks are (map index, run task); each result names its map the same way
        for i, task in tasks:
            f, a, kind = task[3], task[4], task[9]
            self.runs.append((f, a, kind))
            c = self.outcome(f, a)
            yield i, {"frequency": f, "amplitude": a, "kind": kind, "class": c,
                      "status": "failed" if c == "failed" else "completed", "message": "prescribed"}  # fmt: skip


def _map(outcome, amps=(5.0, 5.1, 5.2, 5.3, 5.4, 5.5, 5.6)):
    spec = SweepSpec("housner-block", True, {}, (0.5,), tuple(amps), TOL)
    ex = Prescribed(outcome)
    return frequency_amplitude_map(spec, ex), ex


def test_scan_points_cover_the_interval_at_the_tolerance():
    pts = scan_points(5.7, 5.8, 0.01)
    assert pts == pytest.approx([5.71, 5.72, 5.73, 5.74, 5.75, 5.76, 5.77, 5.78, 5.79], abs=1e-12)
    assert scan_points(1.0, 1.05, 0.02) == pytest.approx([1.0 + 0.05 / 3, 1.0 + 0.1 / 3], abs=1e-9)
    assert scan_points(2.0, 2.01, 0.01) == []


def test_the_lowest_amplitude_seen_not_a_bisection_guess():
    # rocking at 5.23 alone in its grid interval, then from 5.27; a bisection between
    # 5.2 (rest) and 5.3 (rocking) tests 5.25 (rest) and steps over 5.23
    rock = {5.23} | {round(5.27 + 0.01 * i, 2) for i in range(40)}

    def outcome(f, a):
        if a >= 5.5:
            return "overturned"
        return "rocking" if round(a, 2) in rock or a >= 5.3 else "rest"

    mp, ex = _map(outcome)
    t = mp.thresholds[0]
    assert t["rocking_threshold"] == pytest.approx(5.23) and t["rocking_lower"] == pytest.approx(5.22)
    # the class changes again above it (rest at 5.24-5.26): the mixed band
    assert t["rocking_band"] == pytest.approx([5.23, 5.27])
    # overturning from the grid point 5.5: every scan point of 5.4-5.5 tried, none overturned
    assert t["overturning_threshold"] == pytest.approx(5.5) and t["overturning_lower"] == pytest.approx(5.49)
    assert t["overturning_band"] is None
    scans = [a for _, a, kind in ex.runs if kind == "refine"]
    assert len(scans) == len(set(scans))  # no run twice
    # the whole interval of each first appearance is scanned at the tolerance step
    assert sorted(a for a in scans if 5.2 < a < 5.3) == pytest.approx([5.2 + 0.01 * i for i in range(1, 10)])
    assert mp.runs() == {"grid": 7, "scan": len(scans)}


def test_islands_and_bands_above_the_overturning_threshold():
    def outcome(f, a):
        if a < 5.1:
            return "rest"
        if a in (5.3, 5.4):
            return "rocking"  # a safe island above the first overturning
        if a == 5.6:
            return "failed"
        return "overturned" if a >= 5.15 else "rocking"

    mp, _ = _map(outcome)
    t = mp.thresholds[0]
    # the scan from 5.0: 5.01 .. 5.09 rest
    assert t["rocking_threshold"] == pytest.approx(5.1) and t["rocking_lower"] == pytest.approx(5.09)
    assert t["overturning_threshold"] == pytest.approx(5.15)
    assert t["islands"] == [[5.3, 5.4]]  # the failed 5.6 is no island
    # overturning, then not at 5.3-5.4, then again at 5.5: the band ends at the last change
    assert t["overturning_band"] == pytest.approx([5.15, 5.5])
    assert t["rocking_band"] is None


def test_a_failed_run_is_no_class_in_a_band():
    rows = [{"amplitude": a, "class": c} for a, c in ((1.0, "rest"), (1.1, "rocking"), (1.2, "failed"), (1.3, "rocking"))]
    assert mixed_band(rows, lambda r: r["class"] == "rocking", 1.1) is None
    rows[2]["class"] = "rest"
    assert mixed_band(rows, lambda r: r["class"] == "rocking", 1.1) == [1.1, 1.3]


def test_grid_bracket_at_the_first_point_has_nothing_to_scan():
    mp, ex = _map(lambda f, a: "overturned")
    t = mp.thresholds[0]
    assert t["rocking_threshold"] == t["overturning_threshold"] == 5.0
    assert t["rocking_lower"] is None and not [r for r in ex.runs if r[2] == "refine"]


def test_spec_axes_are_the_grid():
    assert axis(5.0, 5.6, 0.1, "a") == (5.0, 5.1, 5.2, 5.3, 5.4, 5.5, 5.6)
