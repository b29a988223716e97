"""The 3D scene of one run per panel: geometry, static scenery, the artists moved per frame.

Geometry (z up, the base axis at the origin, pivot plane z = 0): the arm
runs from the axis to its tip at radius l1, at angle theta1 in the horizontal
plane (theta1 counter-clockwise seen from above, 0 along x); the pendulum
runs from the arm's tip to its centre of mass at distance l2, in the vertical
plane through the tip perpendicular to the arm, theta2 = 0 upright, theta2 > 0
tilted towards the direction in which theta1 grows.  That is the sign of the
model's coupling term +m2 l1 l2 cos(theta2): the kinetic energy of a mass m2
at :func:`arm_and_pendulum`'s centre of mass is the model's (tested against
:func:`furuta_model.energy`).

The pendulum is drawn to its centre of mass, not to a tip: l2 is the only
length of the pendulum the model has.  Its total length is not a parameter,
and the paper's pendulum is not a uniform rod of length 2 l2 (such a rod of
m2 = 0.494 kg would have I2 = m2 (2 l2)^2 / 12 = 6.6e-3 kg m^2 about its
centre, four times the paper's 1.6e-3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from furuta_model import TIME_TOLERANCE, PendulumParameters
from matplotlib.figure import Figure

from .runs import Track

#: Figure resolution [dots per inch]: sizes in pixels are figure inches x DPI.
DPI = 100


def arm_and_pendulum(theta1, theta2, p: PendulumParameters) -> tuple[np.ndarray, np.ndarray]:
    """3D points [m] of the arm's tip and the pendulum's centre of mass (z up, axis at 0).

    Arm tip a = l1 (cos theta1, sin theta1, 0); the pendulum's centre of mass
    a + l2 (sin theta2 e, cos theta2) with e = (-sin theta1, cos theta1, 0),
    the direction in which the tip moves when theta1 grows.  Arrays broadcast;
    the points are the last axis.
    """
    theta1, theta2 = np.asarray(theta1, float), np.asarray(theta2, float)
    c1, s1 = np.cos(theta1), np.sin(theta1)
    arm = np.stack([p.l1 * c1, p.l1 * s1, np.zeros_like(c1)], axis=-1)
    lean = p.l2 * np.sin(theta2)
    bob = arm + np.stack([-lean * s1, lean * c1, p.l2 * np.cos(theta2)], axis=-1)
    return arm, bob


@dataclass
class Panel:
    """The artists of one run's panel, created once and moved frame by frame."""

    track: Track
    arm: object
    pendulum: object
    bob: object
    readout: object
    status: object
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


def _scenery(ax, p: PendulumParameters, reach: float, floor: float) -> None:
    """The static parts of a panel: floor grid, base post, arm path, theta1 = 0.

    The grid's squares are the power of ten below ``reach`` = l1 + l2 (0.1 m
    for the paper's pendulum).
    """
    spacing = 10.0 ** math.floor(math.log10(reach))
    edge = math.floor(reach / spacing) * spacing
    ticks = np.arange(-edge, edge + 0.5 * spacing, spacing)
    # One artist with NaN breaks: every line of the grid costs one projection per frame.
    xs, ys = [], []
    for v in ticks:
        xs += [v, v, np.nan, -edge, edge, np.nan]
        ys += [-edge, edge, np.nan, v, v, np.nan]
    ax.plot(xs, ys, np.full(len(xs), floor), color="0.85", lw=0.6)
    ax.plot([0, 0], [0, 0], [floor, 0], color="0.3", lw=4)
    circle = np.linspace(0, 2 * np.pi, 73)
    ax.plot(p.l1 * np.cos(circle), p.l1 * np.sin(circle), 0 * circle, color="0.6", lw=0.8, ls=":")
    ax.plot([0, edge], [0, 0], [0, 0], color="0.6", lw=0.8, ls="--")


def build_figure(tracks: list[Track], p: PendulumParameters, size: tuple[int, int]):
    """The figure of ``size`` [px], one 3D panel per track, and its time stamp text."""
    fig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    reach = p.l1 + p.l2
    floor = -0.4 * reach
    panels = []
    for i, track in enumerate(tracks):
        ax = fig.add_subplot(1, len(tracks), i + 1, projection="3d")
        # No axes, panes or ticks: they cost 15 times the rest of a frame; the
        # floor grid gives the scale.
        ax.set_axis_off()
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach), zlim=(floor, reach))
        ax.set_box_aspect((2, 2, 1.4))  # the limits' ratio: lengths are not distorted
        ax.view_init(elev=20, azim=-60)
        _scenery(ax, p, reach, floor)
        (arm,) = ax.plot([], [], [], color="tab:blue", lw=3)
        (pendulum,) = ax.plot([], [], [], color="tab:red", lw=2)
        (bob,) = ax.plot([], [], [], "o", color="tab:red", ms=5)
        ax.text2D(0.5, 1.0, track.label, transform=ax.transAxes, fontsize=10, ha="center", va="top")
        readout = ax.text2D(
            0.02, 0.02, "", transform=ax.transAxes, fontsize=7, va="bottom", family="monospace"
        )
        status = ax.text2D(
            0.5,
            0.9,
            "",
            transform=ax.transAxes,
            fontsize=8,
            ha="center",
            va="top",
            color="tab:red",
            fontweight="bold",
        )
        panels.append(Panel(track, arm, pendulum, bob, readout, status))
    stamp = fig.text(0.5, 0.99, "", ha="center", va="top", fontsize=10)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.92, wspace=0.0)
    return fig, panels, stamp


def stamp_decimals(fps: int, speed: float) -> int:
    """Decimals of the time stamp that tell consecutive frames apart (at least 2)."""
    return max(2, math.ceil(-math.log10(speed / fps) - 1e-9))


def draw_frame(
    panels: list[Panel],
    stamp,
    p: PendulumParameters,
    n: int,
    t: float,
    speed: float,
    decimals: int = 2,
) -> None:
    """Move every panel's artists to the rows of frame ``n`` at simulation time ``t`` [s].

    ``decimals``: of the time stamp (:func:`stamp_decimals`).
    """
    pace = "" if speed == 1 else f"   ({speed:g} x real time)"
    stamp.set_text(f"t = {t:.{decimals}f} s{pace}")
    for panel in panels:
        k = panel.rows[n]
        track = panel.track
        arm, bob = arm_and_pendulum(track.theta1[k], track.theta2[k], p)
        panel.arm.set_data_3d([0, arm[0]], [0, arm[1]], [0, arm[2]])
        panel.pendulum.set_data_3d([arm[0], bob[0]], [arm[1], bob[1]], [arm[2], bob[2]])
        panel.bob.set_data_3d([bob[0]], [bob[1]], [bob[2]])
        panel.readout.set_text(
            f"theta1 {math.degrees(track.theta1[k]):8.2f} deg\n"
            f"theta2 {math.degrees(track.theta2[k]):8.2f} deg"
        )
        diverged = track.diverged_at is not None and t >= track.diverged_at - TIME_TOLERANCE
        panel.status.set_text(f"diverged at t = {track.diverged_at:g} s" if diverged else "")
