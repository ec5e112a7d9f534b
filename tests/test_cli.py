"""The command line: JSON keys, files, and exit status 2 on bad input."""

import json
import subprocess
import sys

import pytest
from PIL import Image

from rockslide.cli import main

KEYS = {
    "status", "t_end", "rocked", "t_rock", "overturned", "t_overturn", "max_abs_theta", "slipped",
    "t_first_slip", "n_impacts", "slip_distance", "max_constraint_residual", "t_first_negative_lam_n", "events",
}  # fmt: skip


def test_json_summary(capsys):
    assert main(["simulate", "--model", "no-slide", "--amplitude", "11", "--frequency", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out)
    assert out["status"] == "overturned" and 0.85 < out["t_overturn"] < 1.15


def test_the_command_ends_with_its_output_whole(tmp_path):
    # the command skips the interpreter's teardown: its streams and files are complete, its status kept
    csv = tmp_path / "run.csv"
    argv = ["simulate", "--model", "no-slide", "--amplitude", "11", "--frequency", "0.5", "--json", "--out", str(csv)]
    proc = subprocess.run([sys.executable, "-m", "rockslide", *argv], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "overturned" and 0.85 < out["t_overturn"] < 1.15
    rows = csv.read_text().splitlines()
    assert len(rows) > 100 and rows[-1].count(",") == rows[0].count(",")
    bad = subprocess.run([sys.executable, "-m", "rockslide", *argv, "--rtol", "1"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "rtol" in bad.stderr and "Traceback" not in bad.stderr


def test_files_and_human_summary(tmp_path, capsys):
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    code = main(["simulate", "--preset", "housner-block", "--amplitude", "8", "--frequency", "1", "--duration", "3",
                 "--out", str(csv), "--plot", str(png), "--set", "mu0=0.9"])  # fmt: skip
    assert code == 0
    assert "status" in capsys.readouterr().out
    assert csv.stat().st_size > 1000
    with Image.open(png) as im:
        assert im.size == (960, 960)


def test_free_rocking_and_rk4_options(capsys):
    assert main(["simulate", "--preset", "housner-block", "--amplitude", "0", "--theta0", "0.1", "--duration", "1",
                 "--impact", "housner", "--pivot", "free-flight", "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["n_impacts"] >= 3
    assert main(["simulate", "--model", "no-slide", "--frequency", "0.5", "--duration", "0.3", "--method", "rk4",
                 "--dt", "1e-5", "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out)["status"] == "completed"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--amplitude", "abc"], "--amplitude"),
        (["--frequency", "-1"], "frequency"),
        (["--duration", "0"], "duration"),
        (["--preset", "nope"], "preset"),
        (["--model", "sticky"], "--model"),
        (["--set", "M=-5"], "M"),
        (["--set", "bogus=1"], "bogus"),
        (["--set", "novalue"], "NAME=VALUE"),
        (["--impact", "ratio:3"], "impact"),
        (["--method", "rk4", "--rtol", "1e-6"], "--rtol"),
        (["--dt", "1e-5"], "--dt"),
        (["--out", "x.txt"], "--out"),
        (["--theta0", "nan"], "--theta0"),
        (["--set", "phi=abc"], "phi"),
        (["--set", "slide=0"], "--model"),
        (["--rtol", "1"], "rtol"),
        (["--set", "R=nan"], "R = nan"),
    ],
)
def test_bad_input_exits_2_without_traceback(args, needle):
    proc = subprocess.run([sys.executable, "-m", "rockslide.cli", "simulate", *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--fstep", "0"], "step"),
        (["--fmin", "2", "--fmax", "1"], "range"),
        (["--workers", "0"], "--workers"),
        (["--tol", "-1"], "tol"),
        (["--plot", "x.txt"], "--plot"),
        (["--set", "mu0=-1"], "mu0"),
        (["--preset", "nope"], "preset"),
    ],
)
def test_map_bad_input_exits_2(args, needle, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rockslide.cli", "map", "--quiet", "--out", str(tmp_path / "m.parquet"), *args],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert needle in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "m.parquet").exists()


def test_a_record_with_non_finite_samples_is_named_by_its_file(tmp_path, capsys):
    path = tmp_path / "motion.txt"
    path.write_text("0 0\n0.01 nan\n0.02 1\n")
    assert main(["simulate", "--record", str(path), "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "non-finite" in err[0]


@pytest.mark.parametrize(
    "argv",
    [
        ["map", "--fstep", "1e-6"],
        ["spectrum", "--wstep", "1e-7"],
    ],
)
def test_a_huge_sweep_needs_yes(argv, capsys, tmp_path):
    assert main([*argv, "--quiet", "--out", str(tmp_path / "x.parquet")]) == 2
    err = capsys.readouterr().err
    assert "without --yes" in err and " h on " in err
    assert not (tmp_path / "x.parquet").exists()
