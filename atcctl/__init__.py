"""atcctl: air-traffic-control research with bi-level model predictive control."""

__version__ = "0.1.0"
