"""`mplan lint`: text and JSON output, exit codes, files and folders."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mplan.compiler.cli import main

GOOD = "part p { polygon (0, 0) (3, 0) (3, 1) (0, 2) }\ntask t { squeeze p }\n"
WARN = "part p { polygon (0, 0) (1, 0) (1, 1) (0, 1) }\ntask t { squeeze p }\n"  # W501
BAD = "scene s {\n    bounds (0, 0) (10, 10)\n    friction -0.1\n}\n"  # E301 + W600


def run(*args):
    return subprocess.run([sys.executable, "-m", "mplan.compiler.cli", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.fixture
def files(tmp_path):
    (tmp_path / "good.plan").write_text(GOOD)
    (tmp_path / "warn.plan").write_text(WARN)
    (tmp_path / "bad.plan").write_text(BAD)
    sub = tmp_path / "sub" / "deeper"
    sub.mkdir(parents=True)
    (sub / "nested.plan").write_text(BAD)
    (sub / "notes.txt").write_text("not a plan {")
    return tmp_path


def test_text_format_with_source_line_and_caret(files, capsys):
    assert main(["lint", str(files / "bad.plan")]) == 1
    out = capsys.readouterr()
    lines = out.out.splitlines()
    path = str(files / "bad.plan")
    i = lines.index(f"{path}:3:14: error: friction coefficient -0.1 is negative [E301]")
    assert lines[i + 1] == "        friction -0.1"
    assert lines[i + 2] == "    " + " " * 13 + "^^^^"
    assert f"{path}:1:7: warning: scene 's' is not used by any task [W600]" in lines
    assert "1 file checked: 1 error, 1 warning" in out.err


def test_json_format(files, capsys):
    assert main(["lint", "--format", "json", str(files / "bad.plan")]) == 1
    data = json.loads(capsys.readouterr().out)
    assert isinstance(data, list) and len(data) == 2
    e301 = next(d for d in data if d["code"] == "E301")
    assert {k: e301[k] for k in ("line", "column", "end_line", "end_column", "severity")} == \
        {"line": 3, "column": 14, "end_line": 3, "end_column": 18, "severity": "error"}
    assert e301["file"] == str(files / "bad.plan")
    assert e301["message"] == "friction coefficient -0.1 is negative"
    for d in data:
        assert {"file", "line", "column", "end_line", "end_column", "severity", "code",
                "message"} <= set(d)


def test_json_of_a_clean_file_is_an_empty_array(files, capsys):
    assert main(["lint", "--format", "json", str(files / "good.plan")]) == 0
    assert json.loads(capsys.readouterr().out) == []


def test_exit_codes(files):
    assert main(["lint", str(files / "good.plan")]) == 0
    assert main(["lint", str(files / "warn.plan")]) == 0  # warnings allowed
    assert main(["lint", "--strict", str(files / "warn.plan")]) == 1
    assert main(["lint", "--strict", str(files / "good.plan")]) == 0
    assert main(["lint", str(files / "bad.plan")]) == 1


def test_usage_errors_exit_2(files, capsys):
    with pytest.raises(SystemExit) as e:
        main(["lint"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["lint", "--format", "xml", str(files)])
    assert e.value.code == 2
    empty = files / "empty"
    empty.mkdir()
    assert main(["lint", str(empty)]) == 2
    assert "no .plan files found" in capsys.readouterr().err


def test_folders_recurse_into_plan_files_only(files, capsys):
    assert main(["lint", "--format", "json", str(files)]) == 1
    data = json.loads(capsys.readouterr().out)
    assert {d["file"] for d in data} == {str(files / "bad.plan"), str(files / "warn.plan"),
                                         str(files / "sub" / "deeper" / "nested.plan")}


def test_files_and_folders_together(files, capsys):
    assert main(["lint", str(files / "good.plan"), str(files / "sub")]) == 1
    assert "2 files checked: 1 error, 1 warning" in capsys.readouterr().err


def test_missing_file_is_e001_exit_1(files, capsys):
    assert main(["lint", str(files / "nope.plan")]) == 1
    assert "[E001]" in capsys.readouterr().out


def test_invalid_utf8_is_e001_without_traceback(files):
    (files / "latin1.plan").write_bytes("# caf\xe9\n".encode("latin-1"))
    r = run("lint", str(files / "latin1.plan"))
    assert r.returncode == 1
    assert f"{files / 'latin1.plan'}:1:6: error: the file is not UTF-8 text" in r.stdout
    assert "Traceback" not in r.stderr


def test_subprocess_end_to_end(files):
    r = run("lint", str(files / "bad.plan"))
    assert r.returncode == 1
    assert "[E301]" in r.stdout and "Traceback" not in r.stderr
    r = run("lint", "--format", "json", str(files / "good.plan"))
    assert r.returncode == 0 and json.loads(r.stdout) == []
    r = run("lint", "--bogus", str(files))
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_syntax_errors_render_in_words(files, capsys):
    (files / "syntax.plan").write_text("scene s { bounds (0, 0) (10 10) }\n")
    assert main(["lint", str(files / "syntax.plan")]) == 1
    out = capsys.readouterr().out
    assert f"{files / 'syntax.plan'}:1:29: error: unexpected number 10: expected ',' [E100]" in out
    assert "\n    scene s { bounds (0, 0) (10 10) }\n" + " " * 32 + "^^" in out
