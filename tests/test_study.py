"""The one-command study: figures, data and report."""

import json
import subprocess
import sys

import pandas as pd
import pytest
from PIL import Image

FIGS = {
    "fig4": (1200, 520), "fig4-housner": (1200, 520), "fig4-free-flight": (1200, 520), "fig5": (1000, 450),
    "fig6": (1000, 450), "fig7": (1000, 450), "fig8": (1000, 450), "fig9": (1000, 450), "fig10": (1000, 450),
}  # fmt: skip


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    proc = subprocess.run(
        [sys.executable, "-m", "rockslide.cli", "reproduce", "--quick", "--out", str(out), "--quiet"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    return out, proc


def test_reproduce_quick_writes_every_figure(quick_study):
    out, proc = quick_study
    assert proc.returncode == 0, proc.stderr
    for name, size in FIGS.items():
        png, svg = out / f"{name}.png", out / f"{name}.svg"
        with Image.open(png) as im:
            assert im.size == size
            assert len(im.convert("L").getcolors(maxcolors=1 << 16) or range(99)) > 10  # not a blank image
        assert svg.stat().st_size > 10_000 and svg.read_text().lstrip().startswith("<?xml")


def test_report_lines_hold_and_data_is_there(quick_study):
    out, _ = quick_study
    report = (out / "report.md").read_text()
    checks = [ln for ln in report.splitlines() if ln.startswith("- HOLDS") or ln.startswith("- FAILS")]
    assert len(checks) >= 10 and all(ln.startswith("- HOLDS") for ln in checks)
    assert "## Wall time" in report and "housner" in report
    thresholds = json.loads((out / "thresholds.json").read_text())
    assert set(thresholds) == {f"{v}-{m}" for v in ("preset", "housner", "free-flight") for m in ("slide", "no-slide")}
    df = pd.read_parquet(out / "data-quick" / "map-preset-slide.parquet")
    assert set(df["class"]) <= {"rest", "rocking", "overturned"} and len(df) >= 8 * 26


def test_map_plot(tmp_path):
    png = tmp_path / "map.png"
    proc = subprocess.run(
        [sys.executable, "-m", "rockslide.cli", "map", "--fmin", "1.0", "--fmax", "1.2", "--fstep", "0.2", "--amin", "5",
         "--amax", "12", "--astep", "1", "--tol", "0.1", "--plot", str(png), "--quiet", "--workers", "1"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with Image.open(png) as im:
        assert im.size == (800, 500)


def test_figures_drawn_in_parallel_equal_those_drawn_in_turn(tmp_path):
    import rockslide as rs
    from rockslide.study import render_figures

    run = rs.simulate(rs.preset("nozaki2009"), rs.Sine(11.0, 1.2), 1.0)
    jobs = lambda d: [  # noqa: E731
        ("fig_theta", ({"a": run}, d / "theta", "theta"), {}),
        ("fig_s1", ({"a": run}, d / "s1", "s1"), {}),
    ]
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    serial = render_figures(jobs(tmp_path / "one"), workers=1)
    parallel = render_figures(jobs(tmp_path / "two"), workers=2)
    assert [p.name for p in serial] == [p.name for p in parallel] == ["theta.png", "theta.svg", "s1.png", "s1.svg"]
    for a, b in zip(serial, parallel, strict=True):
        if a.suffix == ".png":
            assert a.read_bytes() == b.read_bytes()
