"""Which optional extra installs which module, for a one-line error when one is missing.

``pip install .`` gives the core the robot needs; the extras add the rest::

    sim    trifinger_simulation, PyBullet, MuJoCo
    train  torch, stable-baselines3, gymnasium, tensorboard
    viz    matplotlib, imageio, pillow
    ray    Ray, the engine for parallel episodes (``parallel``)
"""

from __future__ import annotations

EXTRA_OF_MODULE = {
    "pybullet": "sim",
    "trifinger_simulation": "sim",
    "mujoco": "sim",
    "torch": "train",
    "stable_baselines3": "train",
    "gymnasium": "train",
    "tensorboard": "train",
    "matplotlib": "viz",
    "imageio": "viz",
    "imageio_ffmpeg": "viz",
    "PIL": "viz",
    "ray": "ray",
}


def missing_extra_message(error: ImportError) -> str | None:
    """``"... pip install 'trifinger_hrl[sim]'"`` if ``error`` is an extra's missing module."""
    module = (getattr(error, "name", None) or "").split(".")[0]
    extra = EXTRA_OF_MODULE.get(module)
    if extra is None:
        return None
    return (
        f"this needs the [{extra}] extra ({module} is not installed): "
        f"pip install 'trifinger_hrl[{extra}]'"
    )
