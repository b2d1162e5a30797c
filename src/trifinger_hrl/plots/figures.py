"""The paper's explanatory figures: quintic curves and the contact space."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl.control.quintic import quintic_scaling
from trifinger_hrl.planner.contact_space import HALF_WIDTH_M, USABLE_FRACTION, contacts_from_action
from trifinger_hrl.plots.figure import pyplot, save

FINGER_COLOURS = ("tab:red", "tab:green", "tab:blue")


def plot_quintic(path: str | Path, distance_m: float = 0.1, duration_s: float = 1.0) -> Path:
    """Position, velocity and acceleration of a quintic move of ``distance_m``."""
    plt = pyplot()
    times = np.linspace(0.0, duration_s, 400)
    values = np.array(quintic_scaling(times, duration_s)).T * distance_m
    fig, axes = plt.subplots(1, 3, figsize=(11, 3))
    labels = ("position [m]", "velocity [m/s]", "acceleration [m/s²]")
    for ax, column, label in zip(axes, values.T, labels, strict=True):
        ax.plot(times, column, lw=2)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle(f"quintic move: {distance_m} m in {duration_s} s")
    fig.tight_layout()
    return save(fig, path, dpi=90)


def plot_contacts(path: str | Path, action: np.ndarray | None = None, yaw_rad: float = 0.0) -> Path:
    """Unrolled side faces with the usable area, and the contacts on a 3-D cube."""
    plt = pyplot()
    action = np.zeros(6) if action is None else np.asarray(action)
    contacts = contacts_from_action(action, yaw_rad)
    width = 2 * HALF_WIDTH_M
    usable = USABLE_FRACTION * width
    fig = plt.figure(figsize=(11, 3.8))
    flat = fig.add_subplot(1, 2, 1)
    for face in range(4):
        x0 = face * width
        flat.add_patch(plt.Rectangle((x0, -HALF_WIDTH_M), width, width, fill=False, lw=1.5))
        flat.add_patch(
            plt.Rectangle(
                (x0 + (width - usable) / 2, -usable / 2), usable, usable, color="orange", alpha=0.35
            )
        )
        flat.text(x0 + width / 2, HALF_WIDTH_M + 0.003, ("+x", "+y", "−x", "−y")[face], ha="center")
    for finger, (point, face) in enumerate(
        zip(contacts.points_cube_m, contacts.faces, strict=True)
    ):
        tangent = np.array([-np.sin(face * np.pi / 2), np.cos(face * np.pi / 2), 0.0])
        along = float(point @ tangent)
        flat.plot(
            face * width + width / 2 + along,
            point[2],
            "o",
            ms=10,
            color=FINGER_COLOURS[finger],
            label=f"finger {finger * 120}",
        )
    flat.set_xlim(-0.005, 4 * width + 0.005)
    flat.set_ylim(-HALF_WIDTH_M - 0.005, HALF_WIDTH_M + 0.01)
    flat.set_aspect("equal")
    flat.set_xlabel("perimeter [m]")
    flat.set_ylabel("height on face [m]")
    flat.legend(fontsize=8, loc="lower right")
    flat.set_title("side faces unrolled (orange: usable 60 %)")

    cube = fig.add_subplot(1, 2, 2, projection="3d")
    h = HALF_WIDTH_M
    corners = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)])
    for i, a in enumerate(corners):
        for b in corners[i + 1 :]:
            if np.count_nonzero(a != b) == 1:
                cube.plot(*np.array([a, b]).T, color="k", lw=1)
    for finger, (point, normal) in enumerate(
        zip(contacts.points_cube_m, contacts.normals_cube, strict=True)
    ):
        cube.scatter(*point, s=60, color=FINGER_COLOURS[finger])
        cube.quiver(*(point + 0.02 * normal), *(-0.018 * normal), color=FINGER_COLOURS[finger])
    cube.set_box_aspect((1, 1, 1))
    cube.set_title("contacts and pushing directions (cube frame)")
    fig.tight_layout()
    return save(fig, path, dpi=90)
