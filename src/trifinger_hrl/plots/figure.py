"""The one matplotlib set-up of the package: the off-screen ``Agg`` backend, imported
only when a figure is drawn (matplotlib is the ``viz`` extra), and the save."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the ``Agg`` backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str | Path, dpi: int, make_folder: bool = False) -> Path:
    """Write ``fig`` to ``path`` at ``dpi`` and close it; ``make_folder``: create the
    folder first."""
    import matplotlib.pyplot as plt

    path = Path(path)
    if make_folder:
        path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
