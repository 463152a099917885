"""atcctl: air-traffic-control research with bi-level model predictive control."""

import os

# One BLAS thread: the SQP's dense products are small, and on this project's 2-core machines a
# threaded BLAS made them ten times slower (measured with the prototype, issue 3). Set before
# numpy is first imported; an explicit setting in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
