"""Start-up time of the command line: run by hand,

    python benchmarks/startup.py                    # 15 runs of each command
    python benchmarks/startup.py -n 30 --tree .     # this tree's code, not the installed script
    python benchmarks/startup.py --tree /tmp/old    # another checkout (a git worktree), to compare

Each command is started as a user starts it (the installed ``atcctl`` script, or with ``--tree
DIR`` ``python -c "from atcctl.cli import main; main()"`` in DIR, whose code it then imports),
its wall time measured from the outside, and the median and the range printed. ``--help`` and
``lint`` should not load numpy or the QP stack (tests/test_cli.py checks that they do not).

The machine may be shared and noisy: compare numbers from one session only.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMANDS: tuple[tuple[str, ...], ...] = (
    ("--help",),
    ("run", "--help"),
    ("lint", "examples/head_on.atc"),
    ("lint", "examples/scenario6_four_aircraft.atc"),
)


def wall(argv: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run(argv, cwd=cwd, capture_output=True, check=False)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=15, help="runs of each command")
    parser.add_argument("--tree", type=Path, help="run the code of this checkout instead")
    args = parser.parse_args()
    script = shutil.which("atcctl")
    cwd = ROOT
    if args.tree is not None or script is None:
        # python -c puts the working directory first on sys.path: the tree's atcctl is imported
        cwd = (args.tree or ROOT).resolve()
        head = [sys.executable, "-c", "from atcctl.cli import main; main()"]
    else:
        head = [script]
    print(f"{' '.join(head)} in {cwd}: median (min–max) of {args.n} runs")
    for command in COMMANDS:
        wall([*head, *command], cwd)  # warm the file cache
        times = [wall([*head, *command], cwd) for _ in range(args.n)]
        print(
            f"  atcctl {' '.join(command):45} {statistics.median(times):.3f} s "
            f"({min(times):.3f}–{max(times):.3f})"
        )


if __name__ == "__main__":
    main()
