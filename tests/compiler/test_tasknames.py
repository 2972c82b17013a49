"""Task names that would shadow what the scripts import (or cannot be imported) are E220."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mplan.compiler.checks.tasknames import SCRIPT_PACKAGES, shadowing_reason
from mplan.compiler.cli import main
from mplan.compiler.lint import lint_text

ROOT = Path(__file__).resolve().parents[2]
RECTANGLE = (ROOT / "examples" / "rectangle.plan").read_text()


def _with_task_name(name: str) -> str:
    return RECTANGLE.replace("task orient_block", f"task {name}")


@pytest.mark.parametrize("name", ["mplan", "numpy", "shapely", "json", "argparse", "os", "math",
                                  "class", "None", "lambda"])
def test_shadowing_names_are_rejected(name):
    codes = [d.code for d in lint_text(_with_task_name(name), "t.plan").diagnostics if d.is_error]
    assert codes == ["E220"]


@pytest.mark.parametrize("name", ["orient_block", "drop", "Numpy", "numpy2", "match", "insert"])
def test_ordinary_names_pass(name):
    assert shadowing_reason(name) is None
    assert not [d for d in lint_text(_with_task_name(name), "t.plan").diagnostics if d.is_error]


def test_compile_of_a_task_named_mplan_writes_nothing(tmp_path, capsys):
    src = tmp_path / "m.plan"
    src.write_text(_with_task_name("mplan"))
    assert main(["compile", str(src), "-o", str(tmp_path / "b")]) == 1
    assert not (tmp_path / "b").exists()
    err = capsys.readouterr().err
    assert "E220" in err and "rename the task" in err


def test_the_rule_covers_every_module_a_script_imports(tmp_path):
    """Run a generated script and list the top-level modules it loaded from sys.path: each must
    be a name the rule rejects (so no task script can shadow it)."""
    out = tmp_path / "b"
    assert main(["compile", str(ROOT / "examples" / "funnel.plan"), "--task", "drop", "-o", str(out)]) == 0
    probe = (
        "import json, runpy, sys\n"
        "before = set(sys.modules)\n"
        f"sys.argv = ['drop.py', '--runs', '1']\n"
        "try:\n"
        f"    runpy.run_path({str(out / 'drop.py')!r}, run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "names = {m.split('.')[0] for m in set(sys.modules) - before\n"
        "         if getattr(sys.modules[m], '__file__', None)}\n"
        "print(json.dumps(sorted(names)))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"mplan", "numpy", "shapely"} <= set(loaded)
    assert [m for m in loaded if shadowing_reason(m) is None] == []
    assert SCRIPT_PACKAGES <= set(loaded)
