"""Analysis: delay margins of the paper's consensus law (Theorem 1 and exact), of the loop the
environment simulates (``leader="exact"``) or of the paper's all-nodes loop (``"node"``)."""

from .margins import (
    FORMS,
    LEADERS,
    Loop,
    MarginReport,
    closed_loop,
    delay_margin,
    exact_margin_sweep,
    factor_margin,
    margins,
    simulate_growth,
    simulated_margin,
    symmetric_factor_margin,
    theorem1_bound,
)

__all__ = ["FORMS", "LEADERS", "Loop", "MarginReport", "closed_loop", "delay_margin",
           "exact_margin_sweep", "factor_margin", "margins", "simulate_growth",
           "simulated_margin", "symmetric_factor_margin", "theorem1_bound"]
