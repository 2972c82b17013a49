"""Render time of the examples (median of R runs): each task's SVG and the file's HTML report.

    /tmp/venv/bin/python benchmarks/bench_render.py [--runs R] [FILE ...]

Compiling (planning and verification) is timed separately and is not part of the budget;
rendering includes the simulated trajectories of reach pictures and the runtime physics of
squeeze poses. Budget: rendering an example takes under 2 s.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from mplan.compiler.pipeline import compile_file
from mplan.compiler.render import report_html, task_svg

BUDGET_SECONDS = 2.0
ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(str(p) for p in (ROOT / "examples").glob("*.plan"))


def _median(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("files", nargs="*", default=EXAMPLES)
    args = ap.parse_args(argv)
    over = False
    print(f"{'file':<22} {'compile s':>10} {'svg s (per task)':>28} {'html s':>8}")
    for path in args.files:
        t = time.perf_counter()
        result = compile_file(path)
        compile_s = time.perf_counter() - t
        svg = [_median(lambda task=task, r=result: task_svg(task, plan=r.lint.plan), args.runs)
               for task in result.tasks]
        html = _median(lambda r=result: report_html(r), args.runs)
        over |= html > BUDGET_SECONDS or any(s > BUDGET_SECONDS for s in svg)
        svg_text = ", ".join(f"{task.name} {s:.3f}" for task, s in zip(result.tasks, svg, strict=True))
        print(f"{Path(path).name:<22} {compile_s:>10.2f} {svg_text:>28} {html:>8.3f}")
    print(f"budget {BUDGET_SECONDS:.1f} s per example: {'EXCEEDED' if over else 'ok'}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
