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


# ---- output layout --------------------------------------------------------------------------

def test_summary_comes_last_on_a_line_of_its_own(files):
    """With stdout and stderr in one pipe, the summary follows the diagnostics after a blank
    line (not glued to the last caret line, and not first because stdout was buffered)."""
    r = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "lint",
                        str(files / "bad.plan")], stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True, timeout=120)
    assert r.returncode == 1
    body, summary = r.stdout.rsplit("\n\n", 1)
    assert summary == "1 file checked: 1 error, 1 warning\n"
    assert body.splitlines()[-1].strip().startswith(("^", "hint:"))
    assert "[E301]" in body and "[W600]" in body


# ---- terminal escapes in the source are shown escaped ---------------------------------------

def test_control_characters_of_the_source_are_escaped_and_carets_stay_aligned(files, capsys):
    text = "scene s {\n  bounds (0,0) (10,10)  # \x1b]0;title\x07\x1b[2J\n  friction -0.1  # \x1b[0m\x9b\n}\n"
    (files / "esc.plan").write_text(text)
    assert main(["lint", str(files / "esc.plan")]) == 1
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out and "\x9b" not in out
    lines = out.splitlines()
    i = lines.index(f"{files / 'esc.plan'}:3:12: error: friction coefficient -0.1 is negative [E301]")
    assert lines[i + 1] == "      friction -0.1  # \\x1b[0m\\x9b"
    assert lines[i + 2] == "    " + " " * 11 + "^^^^"


def test_carets_after_escaped_characters_point_at_the_same_text():
    from mplan.compiler.lint import lint_text

    text = "scene s { \x1b\x07 bounds (0,0) (1,1)\u202e friction -0.1 }"
    for d in lint_text(text, "t").diagnostics:
        source_line, carets = d.render(text).splitlines()[1:3]
        col = carets.index("^")
        # what the carets underline in the shown line is the escaped form of the span's text
        raw = text[d.span.column - 1:d.span.end_column - 1]
        shown = raw.replace("\x1b", "\\x1b").replace("\x07", "\\x07").replace("\u202e", "\\u202e")
        assert source_line[col:col + len(carets) - col] == shown, (d, source_line, carets)


def test_escapes_in_the_path_are_shown_escaped(tmp_path, capsys):
    path = tmp_path / "a\x1b[2Jb.plan"
    path.write_text("scene s { friction -0.1 }\n")
    main(["lint", str(path)])
    out = capsys.readouterr().out
    assert "\x1b" not in out and "a\\x1b[2Jb.plan:1:" in out


# ---- many diagnostics of one code are capped per file ---------------------------------------

def test_diagnostics_are_capped_per_code_and_file(files, capsys):
    from mplan.compiler.diagnostics import MAX_PER_CODE

    n = MAX_PER_CODE + 4211
    text = "".join(f"scene s{i} {{ bounds (0, 0) (10, 10) friction -0.1 }}\n" for i in range(n))
    (files / "many.plan").write_text(text)
    (files / "many2.plan").write_text(text)
    assert main(["lint", str(files / "many.plan"), str(files / "many2.plan")]) == 1
    out = capsys.readouterr()
    assert out.out.count("[E301]") == 2 * (MAX_PER_CODE + 1)  # the last kept names its code
    assert out.out.count("[W600]") == 2 * (MAX_PER_CODE + 1)
    assert out.out.count("    ... and 4,211 more [E301] in this file") == 2
    assert f"2 files checked: {2 * n:,} errors, {2 * n:,} warnings" in out.err
    # the diagnostics kept are the first ones of the file, in order
    lines = [ln for ln in out.out.splitlines() if "[E301]" in ln and "more" not in ln]
    assert lines[MAX_PER_CODE - 1].startswith(f"{files / 'many.plan'}:{MAX_PER_CODE}:")
    assert main(["lint", "--format", "json", str(files / "many.plan")]) == 1
    data = json.loads(capsys.readouterr().out)
    e301 = [d for d in data if d["code"] == "E301"]
    assert len(e301) == MAX_PER_CODE and e301[-1]["more"] == 4211
    assert all("more" not in d for d in e301[:-1])


def test_cap_keeps_the_first_of_each_code_and_counts_the_rest():
    from mplan.compiler.diagnostics import Diagnostic, cap_per_code
    from mplan.compiler.model import Span

    diags = [Diagnostic(code, "m", Span(f, line, 1, line, 2))
             for f in ("a", "b") for line in range(1, 8) for code in ("E301", "W600")]
    kept = cap_per_code(diags, limit=3)
    assert [(d.span.file, d.span.line, d.code, d.more) for d in kept] == [
        (f, line, code, 4 if line == 3 else 0)
        for f in ("a", "b") for line in (1, 2, 3) for code in ("E301", "W600")]
    assert sum(d.count for d in kept) == len(diags)
    assert cap_per_code(kept, limit=3) == kept  # capping again changes nothing


# ---- only regular files, of a bounded size ---------------------------------------------------

def test_a_fifo_is_not_read(tmp_path, capsys):
    import os

    fifo = tmp_path / "fifo.plan"
    os.mkfifo(fifo)
    r = run("lint", str(fifo))  # would block forever on open() or read()
    assert r.returncode == 1
    assert f"{fifo}:" in r.stdout and "not a regular file (a named pipe (FIFO))" in r.stdout
    assert "[E001]" in r.stdout
    r = run("lint", str(tmp_path))  # a FIFO named *.plan inside a folder too
    assert r.returncode == 1 and "not a regular file" in r.stdout


def test_a_symlink_to_a_device_is_not_read(tmp_path):
    import os

    link = tmp_path / "zero.plan"
    os.symlink("/dev/zero", link)
    r = run("lint", str(link))  # would read until MemoryError
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "not a regular file (a character device)" in r.stdout


def test_check_source_path_names_what_is_wrong(tmp_path, monkeypatch):
    import os

    from mplan.compiler import lint

    good = tmp_path / "good.plan"
    good.write_text(GOOD)
    os.mkfifo(tmp_path / "fifo.plan")
    assert lint.check_source_path(str(good)) is None
    assert lint.check_source_path(str(tmp_path)) == "not a regular file (a directory)"
    assert lint.check_source_path("/dev/zero") == "not a regular file (a character device)"
    assert lint.check_source_path(str(tmp_path / "fifo.plan")) == \
        "not a regular file (a named pipe (FIFO))"
    assert lint.check_source_path(str(tmp_path / "nope.plan")) == \
        "cannot read the file: No such file or directory"
    monkeypatch.setattr(lint, "MAX_SOURCE_BYTES", 10)
    assert lint.check_source_path(str(good)) == (
        f"the file is {len(GOOD):,} bytes, over the limit of 10 bytes for a source file")


def test_files_over_the_size_limit_get_a_clear_diagnostic(tmp_path, monkeypatch):
    from mplan.compiler import lint

    f = tmp_path / "big.plan"
    f.write_text(GOOD)
    monkeypatch.setattr(lint, "MAX_SOURCE_BYTES", len(GOOD) - 1)
    (d,) = lint.lint_file(str(f)).diagnostics
    assert d.code == "E001" and d.span.file == str(f)
    assert d.message == (f"the file is {len(GOOD):,} bytes, over the limit of "
                         f"{len(GOOD) - 1:,} bytes for a source file")
    assert d.hint == f"mplan reads regular files of up to {len(GOOD) - 1:,} bytes"
    monkeypatch.setattr(lint, "MAX_SOURCE_BYTES", len(GOOD))
    assert lint.lint_file(str(f)).errors == ()


def test_default_size_limit_is_64_mb():
    from mplan.compiler import lint

    assert lint.MAX_SOURCE_BYTES == 64 * 1024 * 1024


def test_lint_file_of_a_directory_or_device_is_a_diagnostic(tmp_path):
    from mplan.compiler.lint import lint_file

    for path, kind in [(tmp_path, "a directory"), ("/dev/zero", "a character device")]:
        (d,) = lint_file(str(path)).diagnostics
        assert (d.code, d.message) == ("E001", f"not a regular file ({kind})")


# ---- long source lines are cut in the caret display -----------------------------------------

def test_a_10000_vertex_polygon_is_not_printed_whole_per_warning(files, capsys):
    from mplan.compiler.diagnostics import MAX_SHOWN_WIDTH

    # duplicate consecutive vertices near the middle of one 10,000-vertex line (W403)
    vertices = [f"({100 * (i % 2)}.{i:05d}, {i // 2}.5)" for i in range(10_000)]
    vertices[5001] = vertices[5000]
    line = "part p { polygon " + " ".join(vertices) + " }"
    (files / "long.plan").write_text(line + "\ntask t { squeeze p }\n")
    main(["lint", str(files / "long.plan")])
    out = capsys.readouterr().out
    assert len(line) > 150_000 and len(out) < 5_000, len(out)
    lines = out.splitlines()
    i = next(k for k, text in enumerate(lines) if "[W403]" in text)
    shown, carets = lines[i + 1], lines[i + 2]
    assert shown.startswith("    ...") and shown.endswith("...")
    assert len(shown) <= 4 + MAX_SHOWN_WIDTH + 6
    col = int(lines[i].split(":")[2])
    start = carets.index("^")
    assert shown[start:len(carets)] == line[col - 1:col - 1 + len(carets) - start]
