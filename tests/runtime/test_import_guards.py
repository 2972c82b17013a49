"""A broken import of mplan's own code fails loudly: no `try: import ... except ImportError`
guard anywhere in the source tree, and no fallback that hides a missing module."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SOURCE_DIRS = ("compiler", "runtime", "grammar")
IMPORT_ERRORS = {"ImportError", "ModuleNotFoundError"}


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    if handler.type is None:
        return True  # a bare except swallows ImportError too
    names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(n, ast.Name) and n.id in IMPORT_ERRORS for n in names)


def _imports_own_code(body) -> bool:
    for stmt in body:
        for node in ast.walk(stmt):
            if isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith("mplan")):
                return True
            if isinstance(node, ast.Import) and any(a.name.startswith("mplan") for a in node.names):
                return True
    return False


def import_guards(text: str) -> list[int]:
    """Line numbers of `try` blocks that import mplan code and catch ImportError."""
    return [node.lineno for node in ast.walk(ast.parse(text))
            if isinstance(node, ast.Try) and _imports_own_code(node.body)
            and any(_catches_import_error(h) for h in node.handlers)]


def test_the_guard_finder_finds_guards():
    assert import_guards("try:\n    from . import x\nexcept ImportError:\n    x = None\n") == [1]
    assert import_guards("try:\n    import mplan.runtime\nexcept (OSError, ModuleNotFoundError):\n    pass\n") == [1]
    assert import_guards("try:\n    import numpy\nexcept ImportError:\n    pass\n") == []
    assert import_guards("from . import x\n") == []


def test_no_source_file_guards_its_own_imports():
    found = []
    for folder in SOURCE_DIRS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            found += [f"{path.relative_to(ROOT)}:{line}" for line in import_guards(path.read_text())]
    assert not found, "try/except ImportError around mplan's own imports: " + ", ".join(found)


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)


def test_missing_squeeze_physics_fails_instead_of_trusting_the_program():
    # Before: the interpreter adopted the program's own final_orientations and said "certain".
    proc = _python(
        "import sys, math\n"
        "sys.modules['mplan.runtime.squeeze_physics'] = None\n"
        "from mplan.runtime import Program, Squeeze, execute\n"
        "class R:\n"
        "    def squeeze(self, a): pass\n"
        "p = Program('r', 'squeeze', (Squeeze(0.0),), part=((0,0),(2,0),(2,1),(0,1)),"
        " period=math.pi, final_orientations=(0.0,))\n"
        "print('certain' if execute(p, R()).goal_certain else 'uncertain')\n")
    assert proc.returncode != 0
    assert "certain" not in proc.stdout
    assert "squeeze_physics" in proc.stderr and ("ImportError" in proc.stderr or "ModuleNotFoundError" in proc.stderr)


def test_missing_render_module_is_an_import_error_not_a_missing_command():
    # Before: `render` silently vanished from the command line ("invalid choice: 'render'").
    proc = _python("import sys\nsys.modules['mplan.compiler.render.cli'] = None\n"
                   "from mplan.compiler.cli import main\nmain(['render', '--help'])\n")
    assert proc.returncode != 0
    assert "ImportError" in proc.stderr or "ModuleNotFoundError" in proc.stderr
    assert "invalid choice" not in proc.stderr
