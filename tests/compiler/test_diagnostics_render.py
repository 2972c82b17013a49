"""Text rendering of diagnostics: byte-identical to the renderer before the line index (kept
here as the reference) on lines of normal length, long lines cut to a window around the span,
and a cost linear in the number of diagnostics however large the file."""

from __future__ import annotations

import time
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from mplan.compiler.diagnostics import (
    MAX_SHOWN_WIDTH,
    Diagnostic,
    _shown,
    cap_per_code,
    render_text,
)
from mplan.compiler.lint import lint_file, lint_text
from mplan.compiler.model import Span

EXAMPLES = sorted((Path(__file__).parents[2] / "examples").rglob("*.plan"))


# ---- the reference: the renderer as it was (one split per file, every character escaped) ---

def _old_lines(source: str) -> list[str]:
    return [t.rstrip("\r") for t in source.split("\n")]


def _old_escape(text: str) -> str:
    return "\n".join("".join(_shown(c) for c in line) for line in text.split("\n"))


def _old_render(d: Diagnostic, text_lines: list[str] | None) -> str:
    s = d.span
    lines = [_old_escape(
        f"{s.file}:{s.line}:{s.column}: {d.severity.value}: {d.message} [{d.code}]")]
    if text_lines is not None and 1 <= s.line <= len(text_lines):
        raw = text_lines[s.line - 1].expandtabs(1)
        end = s.end_column if s.end_line == s.line else len(raw) + 1
        first = min(s.column, len(raw) + 1) - 1
        last = max(first + 1, min(end, len(raw) + 1) - 1)
        shown = [_shown(c) for c in raw]
        lines.append("    " + "".join(shown))
        indent = sum(len(c) for c in shown[:first])
        width = max(1, sum(len(c) for c in shown[first:last]))
        lines.append("    " + " " * indent + "^" * width)
    if d.hint:
        lines.append(_old_escape(f"    hint: {d.hint}"))
    if d.more:
        lines.append(f"    ... and {d.more:,} more [{d.code}] in this file")
    return "\n".join(lines)


def _old_render_text(diagnostics, sources: dict[str, str]) -> str:
    split = {f: _old_lines(s) for f, s in sources.items()}
    return "\n".join(_old_render(d, split.get(d.span.file)) for d in diagnostics)


# ---- byte-identical on the examples and on random files --------------------------------------

def test_examples_render_as_before():
    assert EXAMPLES
    for path in EXAMPLES:
        r = lint_file(str(path))
        sources = {r.path: r.source} if r.source is not None else {}
        assert render_text(r.diagnostics, sources) == _old_render_text(r.diagnostics, sources)


def test_broken_variants_of_the_examples_render_as_before():
    # every example with its numbers made invalid, so that each one carries diagnostics
    for path in EXAMPLES:
        text = path.read_text().replace("0.", "-0.").replace("deg", "").replace("\t", " \t")
        diags = lint_text(text, "x.plan").diagnostics
        assert render_text(diags, {"x.plan": text}) == _old_render_text(diags, {"x.plan": text})


_CHARS = st.sampled_from(list("ab (),-0.1\t\r") + ["\x1b", "\x07", "\x9b", "\u202e", "\x7f", "é"])
_LINE = st.lists(_CHARS, max_size=18).map("".join)  # at most 18 x 6 shown columns: not cut


@st.composite
def _files_with_diagnostics(draw):
    lines = draw(st.lists(_LINE, min_size=1, max_size=8))
    source = "\n".join(lines) + draw(st.sampled_from(["", "\n", "\r\n"]))
    n_lines = source.count("\n") + 1
    diags = []
    for _ in range(draw(st.integers(1, 6))):
        line = draw(st.integers(1, n_lines + 1))  # one past the end: no source line shown
        col = draw(st.integers(1, 24))
        end_line = draw(st.sampled_from([line, line + 1]))
        end_col = draw(st.integers(1, 26))
        hint = draw(st.sampled_from([None, "try \x1b[2J this", "a hint"]))
        diags.append(Diagnostic(draw(st.sampled_from(["E301", "W600", "E100"])), "msg \x07",
                                Span("f.plan", line, col, end_line, end_col), hint,
                                draw(st.sampled_from([0, 0, 4211]))))
    return source, diags


@settings(max_examples=300, deadline=None)
@given(_files_with_diagnostics())
def test_random_files_render_as_before(case):
    source, diags = case
    sources = {"f.plan": source}
    assert render_text(diags, sources) == _old_render_text(diags, sources)
    for d in diags:
        assert d.render(source) == _old_render(d, _old_lines(source))


def test_the_per_code_cap_lines_render_as_before():
    text = "scene s {\n" + "  friction -0.1\n" * 150 + "}\n"
    diags = cap_per_code(lint_text(text, "t.plan").diagnostics)
    assert any(d.more for d in diags)
    assert render_text(diags, {"t.plan": text}) == _old_render_text(diags, {"t.plan": text})


# ---- long lines are cut around the span ------------------------------------------------------

def _cut_lines(line_text: str, col: int, end_col: int) -> tuple[str, str]:
    d = Diagnostic("W403", "m", Span("f", 1, col, 1, end_col))
    shown, carets = d.render(line_text).splitlines()[1:3]
    return shown, carets


@settings(max_examples=300, deadline=None)
@given(st.integers(200, 5000), st.data())
def test_cut_lines_keep_the_carets_under_the_spans_text(length, data):
    # a line of distinct-looking text (digits of the position) with escapes sprinkled in
    pieces = [str(i % 10) if i % 37 else "\x1b" for i in range(length)]
    text = "".join(pieces)
    col = data.draw(st.integers(1, length + 1))
    end_col = data.draw(st.integers(col, length + 2))
    shown, carets = _cut_lines(text, col, end_col)
    body = shown[4:]
    whole = _old_escape(text)
    assert len(body) <= MAX_SHOWN_WIDTH + 2 * len("...")
    assert body.startswith("...") or body.endswith("...")  # the line is wider than the window
    middle = body.removeprefix("...").removesuffix("...")
    assert middle in whole
    assert body.startswith("...") or whole.startswith(middle)
    assert body.endswith("...") or whole.endswith(middle)
    start = carets.index("^")
    n = len(carets) - start
    under = shown[start:start + n]
    span_text = _old_escape(text[col - 1:max(end_col, col + 1) - 1])  # at least one char
    if col > length:  # a caret just past the end of the line
        assert n == 1 and start == len(shown) and not body.endswith("...")
    else:
        # the carets underline a prefix of the span's shown text, ending at the cut if any
        assert under and span_text.startswith(under), (under, span_text)
        assert under == span_text or (shown.endswith("...") and start + n == len(shown) - 3)
        before = shown[:start].removeprefix("    ").removeprefix("...")
        assert whole[:len(_old_escape(text[:col - 1]))].endswith(before)


def test_a_cut_line_shows_markers_and_a_bounded_width():
    polygon = "part p { polygon " + " ".join(f"({i}, {i % 7})" for i in range(10_000)) + " }"
    col = polygon.index("(5000, ") + 1
    shown, carets = _cut_lines(polygon, col, col + len("(5000, 2)"))
    assert shown.startswith("    ...") and shown.endswith("...")
    assert len(shown) <= 4 + MAX_SHOWN_WIDTH + 6
    start = carets.index("^")
    assert shown[start:start + len("(5000, 2)")] == "(5000, 2)" and carets.count("^") == 9
    assert shown[4 + 3:start] == polygon[col - 1 - (start - 7):col - 1]  # the text before


def test_a_long_line_of_a_real_file_is_cut_in_the_lint_output():
    vertices = " ".join(f"({i}, {(i * i) % 11})" for i in range(3_000)) + " (0, 0)"
    text = f"part p {{ polygon {vertices} }}\ntask t {{ squeeze p }}\n"
    diags = lint_text(text, "big.plan").diagnostics
    assert diags
    out = render_text(diags, {"big.plan": text})
    assert max(len(line) for line in out.splitlines()) <= 4 + MAX_SHOWN_WIDTH + 6 + 200
    assert max(len(line) for line in out.splitlines() if line.startswith("    ")) \
        <= 4 + MAX_SHOWN_WIDTH + 6


# ---- cost: linear in the number of diagnostics, not in diagnostics x file size --------------

def _render_seconds(n_diags: int, source: str, n_lines: int) -> float:
    diags = [Diagnostic("E301", "m", Span("f", 1 + (i * 7919) % n_lines, 3, 1 + (i * 7919) % n_lines, 9))
             for i in range(n_diags)]
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        render_text(diags, {"f": source})
        best = min(best, time.perf_counter() - t)
    return best


def test_rendering_is_linear_in_the_number_of_diagnostics():
    n_lines = 200_000
    source = "".join(f"  friction -0.{i}\n" for i in range(n_lines))
    one = _render_seconds(1, source, n_lines)  # mostly indexing the file once
    few = _render_seconds(200, source, n_lines)
    many = _render_seconds(4000, source, n_lines)
    per_diag = max(many - few, 1e-9) / 3800
    # the old renderer split the file per diagnostic: 4000 of them cost 4000 file splits
    assert many < 20 * one + 4000 * 50e-6, (one, few, many)
    assert per_diag < 50e-6, per_diag


def test_a_long_line_costs_no_more_per_diagnostic_than_a_short_one():
    long_line = "x" * 2_000_000
    diags = [Diagnostic("W403", "m", Span("f", 1, 1 + i * 997, 1, 5 + i * 997)) for i in range(300)]
    t = time.perf_counter()
    out = render_text(diags, {"f": long_line})
    seconds = time.perf_counter() - t
    assert len(out) < 300 * (4 + MAX_SHOWN_WIDTH + 6) * 3
    assert seconds < 2.0, seconds  # the whole-line escape took ~0.5 s per diagnostic
