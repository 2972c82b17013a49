"""A long fuzz campaign of the front end: lint in-process, plus some `mplan lint/compile` runs.

    python benchmarks/fuzz_campaign.py [--inputs 10000] [--cli 60] [--seed 1] [--limit 5]
                                       [--out fuzz-failures]

Inputs: random bytes and text, token soups, declaration soups, and mutated examples (numbers
changed to nan, inf, 1e308, -0, huge integers; long names; repeated blocks; deleted,
duplicated and swapped pieces). Every failing input -- an exception, a lint over `--limit`
seconds, a diagnostic outside the file, or a CLI run that exits outside {0, 1, 2}, prints a
traceback or runs past its timeout -- is written to the `--out` folder with a note of what
happened. Prints the figures: inputs, exceptions, hangs, max time, and the time of a 1 MB
input of each generator. Exit status 1 if anything failed. The suite runs a bounded version
(tests/compiler/test_fuzz.py); this is the long one.
"""

from __future__ import annotations

import argparse
import hashlib
import pathlib
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
import traceback

from mplan.compiler.diagnostics import CODES
from mplan.compiler.lint import lint_file, lint_text

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = [p.read_text(encoding="utf-8") for p in sorted((ROOT / "examples").glob("*.plan"))]

KEYWORDS = ["units", "scene", "task", "part", "bounds", "obstacle", "friction", "angle",
            "control", "error", "sensing", "start", "goal", "edge", "region", "directions",
            "max", "steps", "terminate", "squeeze", "push", "gripper", "polygon", "center",
            "point", "box", "disc", "deg", "rad", "auto", "stick", "sense", "mm"]
TOKENS = KEYWORDS + ["s", "p", "t", "frction", "tsak", "{", "}", "(", ")", ",", "0", "1", "-1",
                     "2.5", "1e999", ".5", "90", "#c\n", "\n", "@", "\x1b[2J", "é", "\t"]
EDGE_NUMBERS = ["nan", "inf", "-inf", "1e308", "-1e308", "1e309", "-0", "0", "1e-308",
                "5e-324", "9" * 400, "-" + "9" * 40, "1e200", "360000000", "0.0000001",
                "89.9999999"]
NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
PIECES = re.compile(r"\s+|#[^\n]*|[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|\w+|.", re.S)
BLOCK = re.compile(r"(?:scene|task|part)\s+\w+\s*\{[^{}]*\}", re.S)


class Hang(Exception):
    pass


def _alarm(*_):
    raise Hang


# ---- generators: each takes a Random and a rough size in characters ------------------------

def random_bytes(rng: random.Random, size: int) -> bytes:
    return rng.randbytes(rng.randint(0, size))


def random_text(rng: random.Random, size: int) -> str:
    alphabet = "abcdefgnprstu(){}, .-+e0123456789\n\t#@\x1b\x07\u202e\u00e9\r\x0c"
    return "".join(rng.choice(alphabet) for _ in range(rng.randint(0, size)))


def token_soup(rng: random.Random, size: int) -> str:
    out, n = [], 0
    while n < rng.randint(0, size):
        t = rng.choice(TOKENS) + rng.choice([" ", "\n", "", "  "])
        out.append(t)
        n += len(t)
    return "".join(out)


def declaration_soup(rng: random.Random, size: int) -> str:
    out, n = [], 0
    while n < rng.randint(10, size):
        body = " ".join(rng.choice(TOKENS) for _ in range(rng.randint(0, 14)))
        d = f"{rng.choice(['scene', 'task', 'part', 'tsak'])} n{rng.randint(0, 5)} {{ {body} }}\n"
        out.append(d)
        n += len(d)
    return "".join(out)


def mutated_example(rng: random.Random, size: int) -> str:
    text = rng.choice(EXAMPLES)
    for _ in range(rng.randint(1, 4)):
        op = rng.choice(["number", "number", "edge-all", "name", "repeat", "piece", "delete"])
        text = MUTATIONS[op](rng, text)
    return text[: max(size, 1) * 4]


def _number(rng, text):
    matches = list(NUMBER.finditer(text))
    if not matches:
        return text
    m = rng.choice(matches)
    return text[:m.start()] + rng.choice(EDGE_NUMBERS) + text[m.end():]


def _edge_all(rng, text):
    value = rng.choice(EDGE_NUMBERS)
    return NUMBER.sub(lambda m: value if rng.random() < 0.3 else m.group(), text)


def _long_name(rng, text):
    names = re.findall(r"\b(?:scene|task|part|obstacle|squeeze|push)\s+(\w+)", text)
    if not names:
        return text
    return text.replace(rng.choice(names), "n" * rng.randint(100, 5000))


def _repeat(rng, text):
    blocks = BLOCK.findall(text)
    if not blocks:
        return text
    return text + ("\n" + rng.choice(blocks)) * rng.randint(2, 300)


def _piece(rng, text):
    pieces = PIECES.findall(text)
    i = rng.randrange(len(pieces)) if pieces else 0
    pieces.insert(i, rng.choice(TOKENS) + " ")
    return "".join(pieces)


def _delete(rng, text):
    pieces = PIECES.findall(text)
    if pieces:
        del pieces[rng.randrange(len(pieces))]
    return "".join(pieces)


MUTATIONS = {"number": _number, "edge-all": _edge_all, "name": _long_name, "repeat": _repeat,
             "piece": _piece, "delete": _delete}
GENERATORS = {"bytes": random_bytes, "text": random_text, "tokens": token_soup,
              "declarations": declaration_soup, "mutated": mutated_example}


# ---- running one input --------------------------------------------------------------------

def check_result(result, text: str | None) -> str | None:
    """What is wrong with a lint result: an unknown code, a place outside the file, or one
    syntax error reported twice."""
    lines = text.split("\n") if text is not None else None
    for d in result.diagnostics:
        if d.code not in CODES:
            return f"unknown code {d.code}"
        if lines is not None and d.span.line > 0 and not (
                1 <= d.span.line <= len(lines) and d.span.column <= len(lines[d.span.line - 1]) + 1):
            return f"span outside the file: {d}"
        d.render(text)
        d.to_json()
    places = [(d.span.line, d.span.column) for d in result.diagnostics if d.code[:2] == "E1"]
    if len(places) != len(set(places)):
        return "two syntax errors at one place"
    return None


def lint_one(data: bytes | str, folder: pathlib.Path, limit: float) -> tuple[str | None, float]:
    """(failure or None, seconds) for one input, linted from a file (bytes) or text."""
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, limit)
    t0 = time.perf_counter()
    try:
        if isinstance(data, bytes):
            f = folder / "input.plan"
            f.write_bytes(data)
            result = lint_file(str(f))
            text = result.source
        else:
            result = lint_text(data, "input.plan")
            text = data
        problem = check_result(result, text)
    except Hang:
        return "hang", time.perf_counter() - t0
    except Exception:  # noqa: BLE001 - the campaign records every exception
        return "exception\n" + traceback.format_exc(), time.perf_counter() - t0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    return problem, time.perf_counter() - t0


def cli_one(data: bytes, folder: pathlib.Path, command: str, timeout: float) -> str | None:
    f = folder / "cli.plan"
    f.write_bytes(data)
    args = [sys.executable, "-m", "mplan.compiler.cli", command, str(f)]
    if command == "compile":
        args += ["-o", str(folder / "build")]
    try:
        r = subprocess.run(args, capture_output=True, timeout=timeout, cwd=folder)
    except subprocess.TimeoutExpired:
        return f"hang: {command} ran past {timeout} s"
    out = r.stdout.decode(errors="replace") + r.stderr.decode(errors="replace")
    if r.returncode not in (0, 1, 2) or "Traceback" in out or "internal error" in out:
        return f"{command} exited {r.returncode}\n{out[-4000:]}"
    return None


def save(out: pathlib.Path, kind: str, data: bytes | str, note: str) -> None:
    raw = data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass")
    name = f"{kind}-{hashlib.sha1(raw).hexdigest()[:12]}"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.plan").write_bytes(raw)
    (out / f"{name}.txt").write_text(note, encoding="utf-8")


def one_megabyte(limit: float) -> dict[str, float]:
    """Lint time of a 1 MB input of each generator (repeated until it is that large)."""
    rng = random.Random(7)
    times = {}
    for name, gen in GENERATORS.items():
        if name == "bytes":
            continue
        parts, n = [], 0
        while n < 1_000_000:
            s = gen(rng, 4000)
            parts.append(s + "\n")
            n += len(s) + 1
        text = "".join(parts)
        _, seconds = lint_one(text, pathlib.Path("."), limit * 10)
        times[name] = seconds
    example = max(EXAMPLES, key=len)
    big = (example + "\n") * (1_000_000 // (len(example) + 1))
    shaped = {"repeated example": big, "broken repeated example": big.replace("friction", "frction")}
    shaped.update(_hostile_megabytes())
    for name, text in shaped.items():
        times[name] = lint_one(text, pathlib.Path("."), limit * 10)[1]
    return times


def _hostile_megabytes() -> dict[str, str]:
    """1 MB files shaped against the reader: white space, open heads, nesting, huge tokens,
    and many declarations each with an error."""
    mb = 1_000_000
    return {
        "trailing white space": "units mm" + " " * mb,
        "blank lines": "units mm" + "\n" * mb,
        "braces": "{" * mb,
        "unclosed heads": "scene s {\n" * (mb // 10),
        "parentheses": "part p { polygon " + "(" * mb,
        "one huge number": "scene s { bounds (0,0) (1,1) friction " + "1" * mb + " }",
        "one long name": "scene " + "n" * mb + " { }",
        "points without commas": "part p { polygon " + "(1 2) " * (mb // 6) + "}",
        "empty tasks": "task t { }\n" * (mb // 11),
        "a check error per scene": "scene s { bounds (0,0) (10,10) friction -1 }\n" * (mb // 45),
        "a syntax error per scene": "scene s { @ }\n" * (mb // 14),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inputs", type=int, default=10_000)
    ap.add_argument("--cli", type=int, default=60, help="CLI runs (lint and compile)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--limit", type=float, default=5.0, help="seconds allowed per lint")
    ap.add_argument("--out", default="fuzz-failures", help="folder for failing inputs")
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    out = pathlib.Path(args.out)
    exceptions = hangs = other = 0
    max_time, slowest = 0.0, ""
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        for i in range(args.inputs):
            kind = rng.choice(list(GENERATORS))
            data = GENERATORS[kind](rng, rng.choice([50, 300, 2000, 20000]))
            problem, seconds = lint_one(data, folder, args.limit)
            if seconds > max_time:
                max_time, slowest = seconds, kind
            if problem:
                exceptions += problem.startswith("exception")
                hangs += problem == "hang"
                other += not (problem.startswith("exception") or problem == "hang")
                save(out, kind, data, problem)
            if (i + 1) % 1000 == 0:
                print(f"  {i + 1} inputs, {exceptions} exceptions, {hangs} hangs", flush=True)
        cli_failures = 0
        for i in range(args.cli):
            kind = rng.choice(["mutated", "declarations", "tokens", "bytes"])
            data = GENERATORS[kind](rng, 300)
            raw = data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass")
            command = "compile" if i % 3 == 0 else "lint"
            problem = cli_one(raw, folder, command, timeout=120 if command == "compile" else 30)
            if problem:
                cli_failures += 1
                save(out, f"cli-{command}", raw, problem)
    megabyte = one_megabyte(args.limit)
    print(f"inputs: {args.inputs} in-process ({time.perf_counter() - t_start:.0f} s in all), "
          f"{args.cli} CLI runs")
    print(f"exceptions: {exceptions}, hangs (> {args.limit} s): {hangs}, other failures: "
          f"{other}, CLI failures: {cli_failures}")
    print(f"max lint time: {max_time:.3f} s ({slowest})")
    for name, seconds in megabyte.items():
        print(f"1 MB {name}: {seconds:.2f} s")
    print(f"max time for a 1 MB input: {max(megabyte.values()):.2f} s")
    failed = exceptions + hangs + other + cli_failures
    if failed:
        print(f"failing inputs written to {out}/")
    return 1 if failed or max(megabyte.values()) > 5.0 else 0


if __name__ == "__main__":
    sys.exit(main())
