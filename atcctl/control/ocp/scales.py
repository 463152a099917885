"""The array types every part of the OCP shares, and the units the QP is written in.

The QP's variables and geometric rows are in km, 10 m/s and rad (inputs by their bounds) so that
the backends see numbers of order one; SI stays outside the QP.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

DEG = math.pi / 180.0
LENGTH_SCALE = 1000.0  # m: positions and geometric rows are in km inside the QP
SPEED_SCALE = 10.0  # m/s
HEADING_SCALE = 1.0  # rad
STATE_SCALE = np.array([LENGTH_SCALE, LENGTH_SCALE, SPEED_SCALE, HEADING_SCALE])
