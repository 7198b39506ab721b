"""Analysis: delay margins of the paper's consensus law (Theorem 1 and exact), of the loop the
environment simulates (``leader="exact"``) or of the paper's all-nodes loop (``"node"``).

Modules: ``loop`` (the closed loop), ``closed_forms`` (per-factor margins), ``sweep`` (the
frequency sweep), ``simulate`` (the delay equation simulated), ``margins`` (one number, the report).
"""

from .closed_forms import factor_margin, symmetric_factor_margin, theorem1_bound
from .loop import FORMS, LEADERS, Loop, closed_loop
from .margin_sweep import exact_margin_sweep
from .margins import MarginReport, delay_margin, margins
from .simulate import simulate_growth, simulated_margin

__all__ = ["FORMS", "LEADERS", "Loop", "MarginReport", "closed_loop", "delay_margin",
           "exact_margin_sweep", "factor_margin", "margins", "simulate_growth",
           "simulated_margin", "symmetric_factor_margin", "theorem1_bound"]
