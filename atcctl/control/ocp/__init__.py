"""One MPC layer's optimal-control problem and the sparse QP that linearizes it at an iterate
(docs/control.md, "One layer = one MPC").

- problem.py: the problem's data (Ocp), its exact cost and constraint violations;
- geometry.py: closest approach between samples, tangent half-planes, exit sides, the
  pairs' minima from a plan's chords;
- sparsity.py: the pruned rows, the column layout and the cached sparsity patterns;
- transcription.py: the QP at an iterate (QpBuilder), one method per family of rows;
- scales.py: the array types and the units inside the QP.
"""

from atcctl.control.ocp.geometry import PATH_GRID, chord_minima, closest_approach
from atcctl.control.ocp.problem import (
    MIN_TERMINAL_DISTANCE,
    L1Term,
    Ocp,
    input_changes,
    l1_terms,
    terminal_steps_for,
)
from atcctl.control.ocp.scales import (
    DEG,
    HEADING_SCALE,
    LENGTH_SCALE,
    SPEED_SCALE,
    STATE_SCALE,
    Array,
    IntArray,
)
from atcctl.control.ocp.sparsity import Layout
from atcctl.control.ocp.transcription import INPUT_REGULARIZATION, QpBuilder

__all__ = [
    "DEG",
    "HEADING_SCALE",
    "INPUT_REGULARIZATION",
    "LENGTH_SCALE",
    "MIN_TERMINAL_DISTANCE",
    "PATH_GRID",
    "SPEED_SCALE",
    "STATE_SCALE",
    "Array",
    "IntArray",
    "L1Term",
    "Layout",
    "Ocp",
    "QpBuilder",
    "chord_minima",
    "closest_approach",
    "input_changes",
    "l1_terms",
    "terminal_steps_for",
]
