"""A long fuzz run of ``atcctl lint``, by hand:

    PYTHONPATH=. python benchmarks/fuzz_lint.py                  # 10,000 inputs, seed 0
    PYTHONPATH=. python benchmarks/fuzz_lint.py -n 500 --seed 3  # a quick one
    PYTHONPATH=. python benchmarks/fuzz_lint.py --keep /tmp/fz   # keep the inputs that failed

Each input is a random mutation of an example (tests/test_fuzz.py's generators, here with a
seeded random generator): a few tokens changed (``mutated``), numbers made extreme and units
swapped (``extreme``), or a long input of up to 1 MiB (``long_input``: runs of one character,
deep nesting, thousands of blocks, one huge token). Each is written to a file and linted
in-process as ``atcctl lint FILE`` (text and ``--format json`` in turn) would lint it, and
recorded are: tracebacks (an exception while checking or drawing the file: lint turns it into
exit 3), inputs over the time limit (5 s), and wrong exit codes (anything but 1 for a file with
errors and 0 for one without). The counts are printed at the end; tracebacks once per distinct
place.

The machine may be shared and noisy: a time near the limit may be noise, a time far above it
is not (the quadratic lexer of issue 11 took 27 s on 100 KB).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import random
import sys
import tempfile
import time
import traceback
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import typer

import atcctl.check
import atcctl.cli_lint
from atcctl.check import FileReport
from atcctl.cli_lint import lint_files
from tests.test_fuzz import extreme, long_input, mutated

T = TypeVar("T")
MAX_BYTES = 1 << 20


class Random:
    """tests/test_fuzz.py's Chooser over a seeded random generator."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)

    def pick(self, options: Sequence[T]) -> T:
        return options[self.rng.randrange(len(options))]

    def integer(self, low: int, high: int) -> int:
        return self.rng.randint(low, high)


@dataclass
class Tally:
    inputs: Counter[str] = field(default_factory=Counter)
    tracebacks: list[tuple[str, str]] = field(default_factory=list)  # (kind, traceback)
    slow: list[tuple[str, float, int]] = field(default_factory=list)  # (kind, seconds, bytes)
    wrong_exit: list[tuple[str, int, int]] = field(default_factory=list)  # (kind, got, expected)
    seconds: list[float] = field(default_factory=list)
    slowest: list[tuple[float, str, int, str]] = field(
        default_factory=list
    )  # time, kind, size, head
    total_bytes: int = 0


def _recording(tally: Tally, kind: str, reports: list[FileReport]) -> None:
    """Wrap what lint calls so that an exception's traceback is kept before lint reports it."""

    def check_file(path: Path | str) -> FileReport:
        try:
            report = real_check(path)
        except Exception:
            tally.tracebacks.append((kind, traceback.format_exc()))
            raise
        reports.append(report)
        return report

    def print_report(r: FileReport, out: object) -> None:
        try:
            real_print(r, out)  # type: ignore[arg-type]  # a Console
        except Exception:
            tally.tracebacks.append((kind, traceback.format_exc()))
            raise

    setattr(atcctl.cli_lint, "check_file", check_file)  # noqa: B010 (the name lint calls)
    setattr(atcctl.cli_lint, "_print_report", print_report)  # noqa: B010


real_check = atcctl.check.check_file
real_print = atcctl.cli_lint._print_report


def lint_one(path: Path, as_json: bool) -> int:
    """``atcctl lint [--format json] PATH``'s exit status, its output discarded."""
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            lint_files([path], as_json, None)
        except typer.Exit as e:
            return int(e.exit_code)
    return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=10_000, help="inputs to try (10,000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limit", type=float, default=5.0, help="seconds an input may take (5)")
    ap.add_argument("--long", type=float, default=0.05, help="share of long inputs (0.05)")
    ap.add_argument("--keep", type=Path, help="a directory for the inputs that failed")
    args = ap.parse_args()
    c = Random(args.seed)
    tally = Tally()
    makers: dict[str, Callable[[], str]] = {
        "mutated": lambda: mutated(c),
        "extreme": lambda: extreme(c),
        "long": lambda: long_input(c, MAX_BYTES),
    }
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(args.n):
            r = c.rng.random()
            kind = "long" if r < args.long else "extreme" if r < 0.5 else "mutated"
            source = makers[kind]()
            tally.inputs[kind] += 1
            tally.total_bytes += len(source)
            path = Path(tmp) / f"fuzz{n}.atc"
            path.write_text(source, encoding="utf-8", errors="surrogatepass")
            reports: list[FileReport] = []
            failed_before = len(tally.tracebacks) + len(tally.slow) + len(tally.wrong_exit)
            _recording(tally, kind, reports)
            t0 = time.perf_counter()
            code = lint_one(path, as_json=n % 2 == 1)
            took = time.perf_counter() - t0
            tally.seconds.append(took)
            tally.slowest = sorted([*tally.slowest, (took, kind, len(source), source[:40])])[-5:]
            expected = 1 if reports and reports[0].errors else 0
            if code != expected:
                tally.wrong_exit.append((kind, code, expected))
            if took > args.limit:
                tally.slow.append((kind, took, len(source)))
            failed = len(tally.tracebacks) + len(tally.slow) + len(tally.wrong_exit)
            if args.keep is not None and failed > failed_before:
                args.keep.mkdir(parents=True, exist_ok=True)
                (args.keep / f"fail{n}.atc").write_text(source, encoding="utf-8")
            path.unlink()
            if (n + 1) % 1000 == 0:
                print(f"  {n + 1} inputs, {time.perf_counter() - started:.0f} s", file=sys.stderr)
    _print(tally, args.limit, time.perf_counter() - started)


def _print(tally: Tally, limit: float, wall: float) -> None:
    n = sum(tally.inputs.values())
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(tally.inputs.items()))
    secs = sorted(tally.seconds)
    print(f"inputs: {n} ({kinds}); {tally.total_bytes / 1e6:.1f} MB in all; {wall:.0f} s")
    if secs:
        print(
            f"time per input: median {secs[len(secs) // 2] * 1000:.1f} ms, "
            f"99th percentile {secs[int(len(secs) * 0.99)]:.2f} s, max {secs[-1]:.2f} s"
        )
    print(f"tracebacks: {len(tally.tracebacks)}")
    print(f"inputs over {limit:g} s: {len(tally.slow)}")
    print(f"wrong exit codes: {len(tally.wrong_exit)}")
    places = Counter(tb.strip().splitlines()[-1] for _, tb in tally.tracebacks)
    shown: set[str] = set()
    for kind, tb in tally.tracebacks:
        last = tb.strip().splitlines()[-1]
        if last not in shown:
            shown.add(last)
            print(f"\n--- {places[last]}× ({kind}) ---\n{tb}")
    for took, kind, size, head in reversed(tally.slowest):
        print(f"slowest: {took:.2f} s, {kind}, {size:,} characters, starting {head!r}")
    for kind, took, size in tally.slow[:20]:
        print(f"slow: {kind}, {size:,} bytes, {took:.1f} s")
    for kind, got, expected in tally.wrong_exit[:20]:
        print(f"wrong exit: {kind}, {got} for {expected}")


if __name__ == "__main__":
    main()
