"""Property-based tests of the command line: random argument lists and case files.

Whatever a user types, ``rockslide`` ends with exit status 0 (done), 1 (a
run that failed, its summary printed) or 2 (bad input, one line naming it),
and never with a traceback.  Every run is bounded by ``--max-wall`` so that
no example can hang.
"""

import contextlib
import io
import math

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from rockslide.cli import main

NUMBERS = st.one_of(
    st.sampled_from(["0", "-1", "1e300", "-1e300", "1e-300", "nan", "inf", "-inf", "abc", "", "1,5", "0x10", "2"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-30, max_value=30).map(lambda v: f"{v:.3g}"),
)
SMALL = st.floats(min_value=0.0, max_value=2.0).map(lambda v: f"{v:.3g}")
PARAMS = st.sampled_from(["M", "I", "x0", "y0", "phi", "r", "mu", "mu0", "g", "R", "face", "slide", "bogus", "", "b", "h"])
OPTIONS = {
    "--preset": st.sampled_from(["nozaki2009", "housner-block", "rounded-block", "nope", ""]),
    "--model": st.sampled_from(["slide", "no-slide", "sticky"]),
    "--amplitude": NUMBERS,
    "--frequency": NUMBERS,
    "--duration": st.one_of(SMALL, NUMBERS),
    "--theta0": NUMBERS,
    "--omega0": NUMBERS,
    "--impact": st.sampled_from(["housner", "ratio:0.5", "ratio:2", "ratioXYZ", "newton:0.3", "newton:-1", "foo", ":"]),
    "--pivot": st.sampled_from(["free-flight", "bilateral", "glue"]),
    "--overturn": st.sampled_from(["static", "fall", "never"]),
    "--method": st.sampled_from(["adaptive", "rk4", "euler"]),
    "--dt": st.one_of(st.sampled_from(["1e-4", "1e-3", "1", "0", "1e-300"]), NUMBERS),
    "--rtol": NUMBERS,
    "--pulse": st.sampled_from(["one-sine", "ricker", "rectangular", "cycloidal-c", "square"]),
    "--cycles": st.sampled_from(["1", "2", "0", "-1", "x"]),
    "--pulse-duration": NUMBERS,
    "--max-steps": st.sampled_from(["1", "100", "0", "1.5", "x", "1e30"]),
    "--max-events": st.sampled_from(["1", "5", "0", "-2"]),
}


@st.composite
def simulate_args(draw):
    args = ["simulate", "--json"]
    for name in draw(st.lists(st.sampled_from(sorted(OPTIONS)), max_size=6, unique=True)):
        args += [name, draw(OPTIONS[name])]
    for _ in range(draw(st.integers(0, 2))):
        args += ["--set", f"{draw(PARAMS)}={draw(NUMBERS)}"]
    # every run ends within seconds, whatever the options ask
    return [*args, "--max-wall", "2"]


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: a bad option, exit status 2
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def _check(code, out, err, argv):
    event(f"exit status {code}")
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err, (argv, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) >= 1 and lines[-1].startswith("rockslide: error:"), (argv, err)
    else:
        assert out.strip().startswith("{") and "NaN" not in out and "Infinity" not in out, (argv, out)


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(simulate_args())
def test_random_command_lines_end_cleanly(argv):
    code, out, err = _run(argv)
    _check(code, out, err, argv)


TOML_VALUES = st.one_of(
    st.integers(-5, 5).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(
        lambda v: "nan" if math.isnan(v) else ("inf" if v == math.inf else ("-inf" if v == -math.inf else repr(v)))
    ),
    st.sampled_from(['"abc"', '"nozaki2009"', '"housner-block"', '"slide"', "true", "false", "[1, 2]", '"ratio:0.5"', "{a = 1}"]),
)
TOML_KEYS = st.sampled_from(["amplitude", "frequency", "duration", "preset", "model", "theta0", "impact", "method", "rtol",
                             "dt", "record-dt", "bogus", "max-wall", "out", "json", "set"])  # fmt: skip


@st.composite
def case_files(draw):
    lines = []
    for table in draw(st.lists(st.sampled_from(["model", "excitation", "run", "output"]), max_size=3, unique=True)):
        lines.append(f"[{table}]")
        for k in draw(st.lists(TOML_KEYS, max_size=3, unique=True)):
            if k in ("out", "max-wall"):
                continue  # no files written; the guard stays on the command line
            lines.append(f"{k} = {draw(TOML_VALUES)}")
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from(["[model.set]\nM = -1", "[model.set]\nmu0 = 0.5", "[[x]]", "a = ", "[model", "= 1"])))
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def case_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cases")


@settings(
    max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
@given(text=case_files())
def test_random_case_files_end_cleanly(text, case_dir):
    path = case_dir / "case.toml"
    path.write_text(text)
    argv = ["simulate", "--config", str(path), "--json", "--max-wall", "2"]
    code, out, err = _run(argv)
    _check(code, out, err, text)
