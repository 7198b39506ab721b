"""Pictures of communication graphs; imports matplotlib only when called."""

from __future__ import annotations

import numpy as np

from ..comms.topology import Topology
from .png import save_png


def draw_topology(topology: Topology, positions: np.ndarray, path: str) -> None:
    """Draw nodes at ``positions`` ``(n, 2)``, links as arrows (one-way) or lines, leader in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6), dpi=100)
    a = topology.adjacency
    for i, j, _ in topology.edges:
        if not topology.directed or a[j, i] > 0:
            if i < j:
                ax.plot(*positions[[i, j]].T, color="0.6", lw=1, zorder=1)
        else:
            ax.annotate("", xy=positions[i], xytext=positions[j],
                        arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 1})
    colors = ["tab:blue"] * topology.n
    if topology.leader is not None:
        colors[topology.leader] = "tab:red"
    ax.scatter(*positions.T, c=colors, s=60, zorder=2)
    if topology.n <= 60:
        for k, (x, y) in enumerate(positions):
            ax.annotate(str(k), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_title(f"{topology.name or 'graph'}: {topology.n} nodes, "
                 f"lambda_2 = {topology.algebraic_connectivity:.3g}")
    ax.set_aspect("equal")
    save_png(fig, path, tight=True)
