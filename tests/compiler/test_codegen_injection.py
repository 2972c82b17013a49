"""Generated code never runs what a file or path says: the source path (and anything else from
the input) reaches a script only as the value of a literal, never as Python source."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mplan.compiler.cli import main
from mplan.compiler.codegen import python_string, render_script, script_docstring
from mplan.compiler.pipeline import compile_file

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

NASTY = [
    'x"""\nimport os; os.system("echo PWNED")\n"""y',
    "x'''\nimport os; os.system('echo PWNED')\n'''y",
    "C:\\x41\\N",
    "trailing backslash\\",
    'quote at the end"',
    "tab\tcr\rbell\x07esc\x1b[2Jdel\x7f",
    "zürich-東京-Ω-🙂",
    "line\u2028sep\x85nel\x0cff\x0bvt",
    "\\N{BULLET}\\u0041\\",
]


@pytest.fixture(scope="module")
def rectangle_task():
    result = compile_file(str(EXAMPLES / "rectangle.plan"))
    assert result.ok
    return result.tasks[0]


@pytest.fixture(scope="module")
def reference_body(rectangle_task):
    return _body(render_script(rectangle_task, "examples/rectangle.plan"))


def _body(text: str) -> list[str]:
    """The script's statements after the docstring, as AST dumps."""
    return [ast.dump(node) for node in ast.parse(text).body[1:]]


def _check_script(text: str, task, source: str, reference_body) -> None:
    tree = ast.parse(text)
    assert ast.get_docstring(tree, clean=False) == script_docstring(task, source)
    assert source in ast.get_docstring(tree, clean=False)
    # nothing but the docstring depends on the path: same statements as the reference script
    assert _body(text) == reference_body


@pytest.mark.parametrize("name", NASTY)
def test_nasty_source_paths_stay_in_the_docstring(rectangle_task, reference_body, name):
    _check_script(render_script(rectangle_task, name + ".plan"), rectangle_task, name + ".plan",
                  reference_body)


@given(st.text(alphabet=st.characters(blacklist_categories=(), blacklist_characters="\x00"),
               max_size=60))
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_fuzzed_source_paths_never_change_the_code(rectangle_task, reference_body, path):
    _check_script(render_script(rectangle_task, path), rectangle_task, path, reference_body)


@given(st.text(max_size=80))
@settings(max_examples=500, deadline=None)
def test_python_string_round_trips(text):
    literal = python_string(text)
    assert ast.literal_eval(literal) == text
    assert "\r" not in literal and "\x00" not in literal
    tree = ast.parse(literal)
    assert len(tree.body) == 1 and isinstance(tree.body[0].value, ast.Constant)


def _file_names():
    # what the file system accepts: no "/" and no NUL; the rest is fair game
    return [n.replace("/", "_") for n in NASTY]


@pytest.mark.parametrize("name", _file_names())
def test_compiling_files_with_nasty_names_and_comments(tmp_path, capsys, rectangle_task,
                                                       reference_body, name):
    comment = "".join(ch for ch in name if ch not in "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")
    src = tmp_path / (name + ".plan")
    try:
        src.write_text(f"# {comment}\n" + (EXAMPLES / "rectangle.plan").read_text()
                       + f"\n# {comment} '''\"\"\"\\\n", encoding="utf-8")
    except (OSError, UnicodeEncodeError):
        pytest.skip("the file system does not take this name")
    out = tmp_path / "build"
    assert main(["compile", str(src), "-o", str(out)]) == 0
    text = (out / "orient_block.py").read_text(encoding="utf-8")
    _check_script(text, rectangle_task, str(src), reference_body)


def test_the_reported_injection_does_not_run(tmp_path):
    src = tmp_path / 'x"""\nimport os; os.system("echo PWNED")\n"""y.plan'
    src.write_text((EXAMPLES / "funnel.plan").read_text())
    out = tmp_path / "inj"
    assert main(["compile", str(src), "--task", "drop", "-o", str(out)]) == 0
    proc = subprocess.run([sys.executable, str(out / "drop.py")], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "PYTHONHASHSEED": "0"})
    assert "PWNED" not in proc.stdout + proc.stderr
    assert proc.returncode == 0, proc.stderr
    assert "1/1 runs ended with the goal certain" in proc.stdout


def test_a_backslash_path_compiles_to_a_script_that_runs(tmp_path):
    src = tmp_path / "C:\\x41\\N.plan"
    src.write_text((EXAMPLES / "rectangle.plan").read_text())
    out = tmp_path / "b"
    assert main(["compile", str(src), "-o", str(out)]) == 0
    proc = subprocess.run([sys.executable, str(out / "orient_block.py")], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "SyntaxError" not in proc.stderr


COMMENT_TEXT = st.text(alphabet=st.characters(blacklist_characters="\x00\n\r"), max_size=40)


@given(COMMENT_TEXT, COMMENT_TEXT)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_fuzzed_comments_never_reach_the_script(tmp_path_factory, rectangle_task, reference_body,
                                                before, after):
    folder = tmp_path_factory.mktemp("c")
    src = folder / "c.plan"
    src.write_text(f"# {before}\n" + (EXAMPLES / "rectangle.plan").read_text() + f"\n# {after}",
                   encoding="utf-8", errors="surrogatepass")
    result = compile_file(str(src))
    if not result.ok:  # e.g. a comment text the reader refuses as a file (not UTF-8)
        assert all(d.code == "E001" for d in result.diagnostics if d.is_error)
        return
    text = render_script(result.tasks[0], str(src))
    _check_script(text, result.tasks[0], str(src), reference_body)  # same code as without them


@given(st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,15}", fullmatch=True))
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_fuzzed_task_names_give_a_clean_script_or_E220(rectangle_task, name):
    from dataclasses import replace

    from mplan.compiler.checks.tasknames import shadowing_reason
    from mplan.compiler.lint import lint_text

    text = (EXAMPLES / "rectangle.plan").read_text().replace("orient_block", name)
    errors = [d.code for d in lint_text(text, "t.plan").diagnostics if d.is_error]
    if shadowing_reason(name):
        assert errors == ["E220"]
        return
    assert errors == [] or errors == ["E100"]  # a plan keyword used as a name is a syntax error
    task = replace(rectangle_task, name=name, program=replace(rectangle_task.program, task=name))
    tree = ast.parse(render_script(task, "x.plan"))
    main_def = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "main")
    call = main_def.body[0].value
    assert [k.value.value for k in call.keywords if k.arg == "prog"] == [f"{name}.py"]
