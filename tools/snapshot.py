"""Write every user-visible output of mplan on the examples and a few generated scenes to a
folder, so a behaviour-preserving refactor can be checked byte for byte:

    python tools/snapshot.py OUT_BEFORE      # on the old code
    python tools/snapshot.py OUT_AFTER       # on the new code
    diff -r OUT_BEFORE OUT_AFTER             # must print nothing

Outputs: `lint --format json` and text, `compile --emit json`, the generated scripts,
`backproject` WKT for several directions of every reach task, and `run` summaries.
Every command runs as a subprocess (the CLI as users run it); paths are written relative to
the project so snapshots from two checkouts compare equal.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MPLAN = [sys.executable, "-m", "mplan.compiler.cli"]
DIRECTIONS = ("0", "90", "180", "240", "270", "300")


def mplan(*argv: str) -> str:
    r = subprocess.run([*MPLAN, *argv], cwd=ROOT, capture_output=True, text=True, timeout=600)
    return f"exit {r.returncode}\n--- stdout\n{r.stdout}--- stderr\n{r.stderr}"


def reach_tasks(plan: str) -> list[str]:
    from mplan.compiler.lint import lint_file

    result = lint_file(str(ROOT / plan))
    return [t.name.text for t in (result.plan.tasks if result.plan else ()) if t.kind == "reach"]


def main() -> int:
    out = Path(sys.argv[1]).resolve()
    out.mkdir(parents=True, exist_ok=True)
    for example in sorted((ROOT / "examples").glob("*.plan")):
        rel = str(example.relative_to(ROOT))
        stem = example.stem
        (out / f"{stem}.lint.txt").write_text(mplan("lint", rel))
        (out / f"{stem}.lint.json").write_text(mplan("lint", rel, "--format", "json"))
        (out / f"{stem}.compile.json").write_text(mplan("compile", rel, "--emit", "json"))
        build = out / f"{stem}.build"
        # the output folder's own name is not part of the behaviour: written as <OUT>
        (out / f"{stem}.compile.txt").write_text(
            mplan("compile", rel, "-o", str(build)).replace(str(out), "<OUT>"))
        (out / f"{stem}.run.txt").write_text(mplan("run", rel, "--runs", "5", "--nature",
                                                   "adversarial"))
        for task in reach_tasks(rel):
            for d in DIRECTIONS:
                (out / f"{stem}.{task}.sb{d}.txt").write_text(
                    mplan("backproject", rel, "--task", task, "--direction", d))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
