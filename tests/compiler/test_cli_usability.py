"""The `mplan` command's own usability: --version, --debug, --help texts, backproject's
defaults and angle forms (issue 9, section 5)."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest
from shapely import wkt

from mplan.compiler.cli import _build_parser, main
from mplan.compiler.commands import backproject_cmd
from tests.helpers.square_hole import square_hole_plan

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples"

SQUARE_HOLE = square_hole_plan(scene="hole", task="down", height=60, scene_extra="control error 5 deg",
                               units=False)


def _mplan(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mplan.compiler.cli", *argv],
                          capture_output=True, text=True, timeout=120)


def test_version_names_the_installed_package():
    r = _mplan("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"mplan {version('mplan')}"


def test_internal_errors_are_one_line_unless_debug(monkeypatch, capsys, tmp_path):
    f = tmp_path / "h.plan"
    f.write_text(SQUARE_HOLE)

    def broken(*_a, **_k):
        raise ZeroDivisionError("deliberately broken solver")

    monkeypatch.setattr("mplan.compiler.solvers.backprojection.strong_backprojection", broken)
    assert main(["backproject", str(f), "--direction", "270"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: ZeroDivisionError" in err and "--debug" in err
    for argv in (["--debug", "backproject", str(f), "--direction", "270"],
                 ["backproject", str(f), "--direction", "270", "--debug"]):
        with pytest.raises(ZeroDivisionError):
            main(argv)


def test_every_option_of_every_command_is_described():
    parser = _build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    for name, command in sub.choices.items():
        for action in command._actions:
            assert action.help, f"`mplan {name}` option {action.option_strings or action.dest} has no help"


@pytest.mark.parametrize("written", ["270", "270deg", "270 deg", " 270.0 deg", "-90"])
def test_direction_forms(written):
    assert backproject_cmd.direction_degrees(written) % 360 == 270


@pytest.mark.parametrize("written", ["east", "270 rad", "inf", "nan", ""])
def test_bad_directions_are_usage_errors(written, tmp_path):
    f = tmp_path / "h.plan"
    f.write_text(SQUARE_HOLE)
    r = _mplan("backproject", str(f), "--direction", written)
    assert r.returncode == 2 and "--direction" in r.stderr and "Traceback" not in r.stderr


def test_backproject_takes_the_only_reach_task(tmp_path):
    f = tmp_path / "h.plan"
    f.write_text(SQUARE_HOLE)
    r = _mplan("backproject", str(f), "--direction", "270deg")
    assert r.returncode == 0, r.stderr
    named = _mplan("backproject", str(f), "--task", "down", "--direction", "270 deg")
    assert r.stdout == named.stdout
    sb = wkt.loads(r.stdout)
    assert sb.covers(wkt.loads("POINT (50 10)"))  # the goal edge itself


def test_backproject_asks_for_a_task_when_there_are_several():
    r = _mplan("backproject", str(EX / "funnel.plan"), "--direction", "270")
    assert r.returncode == 2
    assert "2 reach tasks (drop, enter_throat): choose one with --task" in r.stderr
    r = _mplan("backproject", str(EX / "rectangle.plan"), "--direction", "270")
    assert r.returncode == 2 and "no reach task" in r.stderr
