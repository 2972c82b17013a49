"""Code generation: deterministic, ruff-clean scripts that depend only on mplan.runtime;
atomic output; the golden script."""

from __future__ import annotations

import ast
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mplan.compiler.cli import main
from mplan.compiler.codegen import GENERATED_MARKER, render_script
from mplan.compiler.outputs import write_atomically
from mplan.compiler.pipeline import compile_file

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
GOLDEN = Path(__file__).with_name("golden") / "orient_block.py"


@pytest.fixture(scope="module")
def rectangle():
    result = compile_file(str(EXAMPLES / "rectangle.plan"))
    assert result.ok, result.diagnostics
    return result


def _imports(text: str) -> set[str]:
    mods = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            mods.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            mods.add(node.module)
    return mods


def test_script_is_deterministic_and_depends_only_on_the_runtime(rectangle):
    task = rectangle.tasks[0]
    a = render_script(task, "examples/rectangle.plan")
    b = render_script(compile_file(str(EXAMPLES / "rectangle.plan")).tasks[0], "examples/rectangle.plan")
    assert a == b
    mods = _imports(a)
    assert all(m == "sys" or m.startswith("mplan.runtime") for m in mods), mods
    assert "examples/rectangle.plan" in a and "mplan.program/1" in a


def test_script_literal_holds_degrees_radians_and_the_verification(rectangle):
    text = render_script(rectangle.tasks[0], "x.plan")
    ns: dict = {}
    exec(compile(text, "orient_block.py", "exec"), ns)  # noqa: S102 - our own output
    lit = ns["PROGRAM_LITERAL"]
    for step in lit["steps"]:
        assert math.isclose(math.radians(step["angle_deg"]), step["angle_rad"], abs_tol=1e-12)
    assert lit["verification"] == rectangle.tasks[0].program.verification
    assert ns["PROGRAM"].to_literal()["steps"] == lit["steps"]


@pytest.mark.skipif(shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
                    reason="ruff not installed")
def test_generated_scripts_pass_ruff(tmp_path, rectangle):
    out = tmp_path / "build"
    assert main(["compile", str(EXAMPLES / "rectangle.plan"), "-o", str(out)]) == 0
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    proc = subprocess.run([ruff, "check", "--isolated", "--select", "E,F,W,I,B", "--line-length", "120",
                           str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_golden_script(rectangle):
    """Regenerate with: python -m mplan.compiler.cli compile examples/rectangle.plan -o tests/compiler/golden
    (run from the repository root)."""
    text = render_script(rectangle.tasks[0], "examples/rectangle.plan")
    assert GOLDEN.read_text() == text


def test_write_atomically_writes_all_or_nothing(tmp_path, monkeypatch):
    target = tmp_path / "out"
    target.mkdir()
    (target / "keep.py").write_text("old\n")
    calls = {"n": 0}
    real_fdopen = os.fdopen

    def failing_fdopen(fd, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            os.close(fd)
            raise OSError("disk full")
        return real_fdopen(fd, *a, **k)

    monkeypatch.setattr(os, "fdopen", failing_fdopen)
    with pytest.raises(OSError):
        write_atomically({str(target / "keep.py"): "new\n", str(target / "other.py"): "x\n"})
    assert (target / "keep.py").read_text() == "old\n"
    assert sorted(p.name for p in target.iterdir()) == ["keep.py"]
    monkeypatch.setattr(os, "fdopen", real_fdopen)
    write_atomically({str(target / "keep.py"): "new\n", str(target / "other.py"): "x\n"})
    assert (target / "keep.py").read_text() == "new\n" and (target / "other.py").read_text() == "x\n"


def test_compile_with_lint_errors_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.plan"
    bad.write_text("part p { polygon (0,0) (1,0) (2,0) }\ntask t { squeeze p }\n")
    out = tmp_path / "build"
    assert main(["compile", str(bad), "-o", str(out)]) == 1
    assert not out.exists()
    assert "E401" in capsys.readouterr().err


def test_compile_that_fails_for_one_task_leaves_existing_files(tmp_path, capsys):
    src = tmp_path / "two.plan"
    src.write_text((EXAMPLES / "rectangle.plan").read_text()
                   + "\ntask impossible {\n    squeeze block\n    gripper error 89 deg\n}\n")
    out = tmp_path / "build"
    out.mkdir()
    previous = f"#!/usr/bin/env python3\n{GENERATED_MARKER}\nprevious\n"
    (out / "orient_block.py").write_text(previous)
    assert main(["compile", str(src), "-o", str(out)]) == 1
    assert (out / "orient_block.py").read_text() == previous
    assert sorted(p.name for p in out.iterdir()) == ["orient_block.py"]
    err = capsys.readouterr().err
    assert "E700" in err and "impossible" in err
    assert f"now stale: {out / 'orient_block.py'}" in err
