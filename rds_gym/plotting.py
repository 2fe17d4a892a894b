"""Saving figures, shared by the paper's experiments and the bench (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

from rds_gym.persistence import atomic_write_bytes

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plt", "save"]


def save(fig: plt.Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG atomically (a failed run never leaves half a figure) and close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path
