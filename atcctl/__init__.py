"""atcctl: air-traffic-control research with bi-level model predictive control.

The Python API (docs/python.md) is re-exported here from :mod:`atcctl.api`: :func:`load`,
:func:`read_log`, :func:`plot`, :class:`Scenario`, :class:`Result`, :class:`Trajectory` and the
errors, all :class:`AtcctlError`. They are imported on first use (module ``__getattr__``), so
that ``import atcctl`` stays as cheap as ``atcctl --help`` needs it.
"""

import os
from typing import TYPE_CHECKING

# One BLAS thread: the SQP's dense products are small, and on this project's 2-core machines a
# threaded BLAS made them ten times slower (measured with the prototype, issue 3). Set before
# numpy is first imported; an explicit setting in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

if TYPE_CHECKING:
    from atcctl.api import (
        AtcctlError,
        LogReadError,
        OptionError,
        Result,
        RunError,
        Scenario,
        ScenarioError,
        Trajectory,
        load,
        plot,
        read_log,
    )

__version__ = "0.1.0"

__all__ = [
    "AtcctlError",
    "LogReadError",
    "OptionError",
    "Result",
    "RunError",
    "Scenario",
    "ScenarioError",
    "Trajectory",
    "__version__",
    "load",
    "plot",
    "read_log",
]

_API = frozenset(__all__) - {"__version__"}


def __getattr__(name: str) -> object:
    if name in _API:
        from atcctl import api

        return getattr(api, name)
    raise AttributeError(f"module 'atcctl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
