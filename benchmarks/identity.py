"""Behaviour unchanged? Runs every controller of every example with two trees of atcctl and
compares what they produce: run by hand,

    python benchmarks/identity.py --base HEAD~3          # this tree against a commit
    python benchmarks/identity.py --base main --only head_on.atc --jobs 2

The base commit's outcomes are cached (``--cache``), so a second check runs only this tree.

For each example and each controller the file defines, ``atcctl run FILE --controller C --json``
and then ``atcctl report LOG --json`` are run with each tree (a commit is checked out into a
temporary ``git worktree``), and compared:

- the ``--json`` documents of ``run`` and ``report``: every value equal (floats by their exact
  value), keys the new tree adds are listed as additions, keys it drops are differences;
- the MCAP log, message by message on every topic: the same topics, times and JSON values.

Wall-clock figures (solve, build and total times; compute totals, means, maxima, real-time
margins and ratios, and eq. 29 reductions) are not behaviour and are left out of both. Exit
status 0 when every run agrees, 1 otherwise, with each difference printed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"

# Measured wall and CPU time, not behaviour: dropped before comparing.
TIMING_KEYS = frozenset(
    {
        "build_time_s",
        "solve_time_s",
        "total_time_s",
        "build_cpu_s",
        "solve_cpu_s",
        "total_cpu_s",
        "total_s",
        "mean_s",
        "max_s",
        "cpu_total_s",
        "cpu_mean_s",
        "cpu_max_s",
        "realtime_margin",
        "cpu_realtime_margin",
        "reduction_vs_sl_ac",
        "reduction_vs_sl_ac_wall",
        "compute_runs",
        "compute_median",
        "reduction_runs",
    }
)
# Paths differ between the two trees' temporary directories.
PATH_KEYS = frozenset({"log", "file"})


def controllers_of(example: Path) -> list[str]:
    names = re.findall(r"^controller\s+([A-Za-z0-9_-]+)", example.read_text(), re.MULTILINE)
    return list(dict.fromkeys(names))


def strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {
            k: ("<path>" if k in PATH_KEYS else strip(v))
            for k, v in value.items()
            if k not in TIMING_KEYS
        }
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value


def differences(old: Any, new: Any, where: str, out: list[str], added: list[str]) -> None:
    if isinstance(old, dict) and isinstance(new, dict):
        for k in old:
            if k not in new:
                out.append(f"{where}.{k}: dropped")
            else:
                differences(old[k], new[k], f"{where}.{k}", out, added)
        added.extend(f"{where}.{k}" for k in new if k not in old)
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            out.append(f"{where}: {len(old)} items, now {len(new)}")
        for i, (a, b) in enumerate(zip(old, new, strict=False)):
            differences(a, b, f"{where}[{i}]", out, added)
    elif (type(old) is not type(new) or old != new) and not (
        isinstance(old, float) and old != old and isinstance(new, float) and new != new  # NaN
    ):
        out.append(f"{where}: {old!r}, now {new!r}")


def log_messages(path: Path) -> list[tuple[str, int, Any]]:
    with open(path, "rb") as f:
        return [
            (channel.topic, message.log_time, strip(json.loads(message.data)))
            for _, channel, message in make_reader(f).iter_messages()
        ]


@dataclass(frozen=True)
class Outcome:
    run_json: Any
    report_json: Any
    messages: list[tuple[str, int, Any]]
    exit_code: int


def atcctl(tree: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(tree), "NO_COLOR": "1", "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-c", "from atcctl.cli import main; main()", *args],
        env=env,
        capture_output=True,
        text=True,
        cwd=tree,
        check=False,
    )


def outcome(tree: Path, example: Path, controller: str, logs: Path) -> Outcome:
    log = logs / f"{example.stem}.{controller}.mcap"
    log.unlink(missing_ok=True)
    # The path relative to the tree, so that both trees log the same string.
    ran = atcctl(
        tree, "run", f"examples/{example.name}", "-c", controller, "--out", str(log), "--json"
    )
    if ran.returncode not in (0, 130):
        raise RuntimeError(f"{tree}: run {example.name} {controller}: {ran.stderr.strip()}")
    reported = atcctl(tree, "report", str(log), "--json")
    if reported.returncode != 0:
        raise RuntimeError(f"{tree}: report {log}: {reported.stderr.strip()}")
    return Outcome(
        strip(json.loads(ran.stdout)),
        strip(json.loads(reported.stdout)),
        log_messages(log),
        ran.returncode,
    )


def compare(old: Outcome, new: Outcome, label: str) -> tuple[list[str], list[str]]:
    out: list[str] = []
    added: list[str] = []
    if old.exit_code != new.exit_code:
        out.append(f"exit status {old.exit_code}, now {new.exit_code}")
    differences(old.run_json, new.run_json, "run --json", out, added)
    differences(old.report_json, new.report_json, "report --json", out, added)
    if len(old.messages) != len(new.messages):
        out.append(f"log: {len(old.messages)} messages, now {len(new.messages)}")
    for i, (a, b) in enumerate(zip(old.messages, new.messages, strict=False)):
        if a[:2] != b[:2]:
            out.append(f"log message {i}: {a[0]} at {a[1]}, now {b[0]} at {b[1]}")
            break
        before = len(out)
        differences(a[2], b[2], f"log {a[0]} #{i}", out, added)
        if len(out) > before + 5:
            break
    return out, sorted(set(re.sub(r"\[\d+\]|#\d+", "", a) for a in added))


def cached_outcome(cache: Path, tree: Path, example: Path, controller: str, logs: Path) -> Outcome:
    """The base tree's outcome, computed once per commit (the base does not change)."""
    file = cache / f"{example.stem}.{controller}.json"
    if file.exists():
        run_json, report_json, messages, code = json.loads(file.read_text())
        return Outcome(run_json, report_json, [tuple(m) for m in messages], code)
    found = outcome(tree, example, controller, logs)
    file.write_text(
        json.dumps([found.run_json, found.report_json, found.messages, found.exit_code])
    )
    return found


@contextmanager
def worktree(rev: str) -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="atcctl-base-") as tmp:
        path = Path(tmp) / "tree"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), rev],
            check=True,
            capture_output=True,
        )
        try:
            yield path
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(path)],
                check=False,
                capture_output=True,
            )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the commit to compare this tree with")
    parser.add_argument("--only", nargs="*", default=None, help="example file names")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--cache",
        default=str(Path(tempfile.gettempdir()) / "atcctl-identity"),
        help="where the base commit's outcomes are kept between calls (default: %(default)s)",
    )
    args = parser.parse_args()
    examples = sorted(EXAMPLES.glob("*.atc"))
    if args.only:
        examples = [e for e in examples if e.name in args.only]
    cases = [(e, c) for e in examples for c in controllers_of(e)]
    failed = 0
    additions: set[str] = set()
    sha = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", args.base], capture_output=True, text=True, check=True
    ).stdout.strip()
    cache = Path(args.cache) / sha
    cache.mkdir(parents=True, exist_ok=True)
    with worktree(sha) as base, tempfile.TemporaryDirectory() as tmp:
        logs = {"base": Path(tmp) / "base", "this": Path(tmp) / "this"}
        for d in logs.values():
            d.mkdir()

        def one(case: tuple[Path, str]) -> tuple[str, list[str], list[str]]:
            example, controller = case
            old = cached_outcome(cache, base, example, controller, logs["base"])
            new = outcome(ROOT, example, controller, logs["this"])
            return (f"{example.name} {controller}", *compare(old, new, controller))

        with ThreadPoolExecutor(max(1, args.jobs)) as pool:
            for label, diffs, added in pool.map(one, cases):
                additions.update(added)
                if diffs:
                    failed += 1
                    print(f"DIFFERENT {label}")
                    for line in diffs[:20]:
                        print(f"    {line}")
                else:
                    print(f"identical {label}", flush=True)
    if additions:
        print("keys this tree adds: " + ", ".join(sorted(additions)))
    print(f"{len(cases) - failed} of {len(cases)} runs identical to {args.base}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
