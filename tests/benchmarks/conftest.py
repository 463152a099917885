"""benchmarks/ holds scripts run by hand, not a package: its tests import them by their own
names (``import saving``), as mypy, given the directory, knows them."""

from __future__ import annotations

import sys

from tests.conftest import ROOT

sys.path.append(str(ROOT / "benchmarks"))
