"""Analysis: delay margins of the paper's consensus law (Theorem 1 and exact)."""

from .margins import (
    MarginReport,
    exact_margin_sweep,
    margins,
    simulate_growth,
    simulated_margin,
    symmetric_factor_margin,
    theorem1_bound,
)

__all__ = ["MarginReport", "exact_margin_sweep", "margins", "simulate_growth",
           "simulated_margin", "symmetric_factor_margin", "theorem1_bound"]
