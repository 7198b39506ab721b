"""One way to save a matplotlib figure: render to PNG in memory, close the figure, write atomically.

So an interrupted run never leaves half a picture, and every figure of the project is written the
same way.
"""

from __future__ import annotations

import io
from pathlib import Path

from ..util.atomic import atomic_write_bytes


def save_png(fig, path: str | Path, *, dpi: float | None = None, tight: bool = False) -> Path:
    """Write ``fig`` to ``path`` as PNG (``dpi`` None keeps matplotlib's setting; ``tight`` crops
    to the drawn content) and close it."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight" if tight else None)
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
    return Path(path)
