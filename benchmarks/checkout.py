"""The checkout a benchmark ran from, as the pages it writes name it."""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from pathlib import Path


def describe(root: Path, paths: Sequence[str] = (), clean: str = "") -> str:
    """The short commit of the checkout at ``root``, then " with uncommitted changes" when
    ``paths`` (default: anything) have any, else ``clean``; "unknown" without git."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", *(["--", *paths] if paths else [])],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        return head + (" with uncommitted changes" if dirty else clean)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
