"""Case files: a command's options in TOML, the command line overriding them."""

import json
import shutil
from pathlib import Path

import pytest

from rockslide.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_json(argv, capsys):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_a_case_file_gives_the_same_run_as_the_command_line(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(
        '[model]\npreset = "housner-block"\nimpact = "newton:0.2"\n[model.set]\nb = 0.4\nh = 1.2\nmu0 = 0.8\n'
        "[excitation]\namplitude = 7.5\nfrequency = 1.5\n[run]\nduration = 3\n"
    )
    from_file = run_json(["simulate", "--config", str(case), "--json"], capsys)
    from_cli = run_json(["simulate", "--preset", "housner-block", "--impact", "newton:0.2", "--set", "b=0.4", "--set", "h=1.2",
                         "--set", "mu0=0.8", "--amplitude", "7.5", "--frequency", "1.5", "--duration", "3", "--json"], capsys)  # fmt: skip
    assert from_file == from_cli
    # the command line overrides the file, settings included
    # 2.5 m/s^2 lies below g b/h = 3.27 m/s^2 for the file's b = 0.4, above 1.64 m/s^2 for b = 0.2
    low = run_json(["simulate", "--config", str(case), "--amplitude", "2.5", "--json"], capsys)
    slender = run_json(["simulate", "--config", str(case), "--amplitude", "2.5", "--set", "b=0.2", "--json"], capsys)
    assert from_file["rocked"] and not low["rocked"] and slender["rocked"]


def test_paths_in_a_case_file_are_relative_to_it(tmp_path, capsys):
    shutil.copytree(EXAMPLES / "records", tmp_path / "records")
    case = tmp_path / "rec.toml"
    case.write_text('[excitation]\nrecord = "records/synthetic-rock.AT2"\npga = 3.0\n[model]\npreset = "housner-block"\n'
                    '[output]\nplot = "run.png"\n')  # fmt: skip
    d = run_json(["simulate", "--config", str(case), "--json"], capsys)
    assert d["status"] == "completed" and (tmp_path / "run.png").exists()


@pytest.mark.parametrize(
    "text, words",
    [
        ("[model]\nwobble = 1\n", ["model.wobble", "a key of this command"]),
        ('[run]\nduration = "long"\n', ["run.duration", "a number"]),
        ('[model]\nmodel = "sticky"\n', ["model.model", "slide, no-slide"]),
        ("[model]\nset = 3\n", ["model.set", "table"]),
        ('[output]\njson = "yes"\n', ["output.json", "true or false"]),
        ("this is = not [toml", ["valid TOML"]),
    ],
)
def test_bad_case_files_name_the_key(tmp_path, capsys, text, words):
    case = tmp_path / "bad.toml"
    case.write_text(text)
    assert main(["simulate", "--config", str(case)]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words) and "Traceback" not in err


def test_shipped_case_files_are_valid(tmp_path):
    from rockslide.cli import build_parser
    from rockslide.io.case import load_case

    parser = build_parser()
    for name, cmd in (("block-record.toml", "simulate"), ("map-block.toml", "map"), ("fragility-block.toml", "fragility")):
        values = load_case(EXAMPLES / name, parser.subcommands[cmd])
        assert values
