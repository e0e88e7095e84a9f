"""The figure of a real-road run: the road's geometry along u, the wheel paths' heights, the
tyre forces, and the criteria beside them.

The curves are shaded in every panel, so that what they do to the forces lines up with where
they are. Over a long road the raw forces are a band (the roughness); their moving average over
SMOOTH_M is drawn on top, which is the quasi-static load each wheel carries along the road.
The command imports this module inside interrupts.loading() (matplotlib's C extensions).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..atomic_file import save_figure_atomically  # noqa: E402
from .results import CURVATURE_RESOLUTION_1_M, piece_name  # noqa: E402

#: Moving-average window of the forces [m], drawn where the section is 20 windows or more.
SMOOTH_M = 10.0
#: At most this many points per raw trace are drawn (the figure is 1400 pixels wide).
MAX_POINTS = 12_000
WHEEL_STYLE = {
    "fl": ("front left", "tab:blue"),
    "rl": ("rear left", "navy"),
    "fr": ("front right", "tab:red"),
    "rr": ("rear right", "darkred"),
}
CURVE_SHADE = {"left": "#dbe9f6", "right": "#fbe3d6"}
DPI = 100


def _moving_average(values: np.ndarray, samples: int) -> np.ndarray:
    kernel = np.ones(samples) / samples
    return np.convolve(values, kernel, mode="same")


def curve_spans(u_m: np.ndarray, curvature_1_m: np.ndarray) -> list[tuple[float, float, float]]:
    """(u from, u to, the sharpest curvature) of each stretch curving one way, transitions
    included."""
    sign = np.where(np.abs(curvature_1_m) < CURVATURE_RESOLUTION_1_M, 0, np.sign(curvature_1_m))
    edges = np.flatnonzero(np.diff(sign) != 0) + 1
    bounds = np.concatenate([[0], edges, [sign.size]])
    spans = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        if sign[a] != 0:
            sharpest = curvature_1_m[a:b][np.argmax(np.abs(curvature_1_m[a:b]))]
            spans.append((float(u_m[a]), float(u_m[b - 1]), float(sharpest)))
    return spans


def _shade(axes, spans) -> None:
    for ax in axes:
        for start, end, kappa in spans:
            ax.axvspan(start, end, color=CURVE_SHADE["left" if kappa > 0 else "right"], lw=0)


def _symmetric(values: np.ndarray) -> tuple[float, float]:
    """Limits symmetric about 0, so that the two axes' zeros meet."""
    reach = 1.15 * float(np.max(np.abs(values))) or 1.0
    return -reach, reach


def _geometry_panel(ax, table: pd.DataFrame, spans, every: int) -> None:
    u = table["u_m"].to_numpy()[::every]
    crossfall_pct = 100 * table["crossfall"].to_numpy()
    curvature_1_km = 1000 * table["curvature_1_m"].to_numpy()
    ax.plot(u, crossfall_pct[::every], color="tab:green", lw=1.4)
    ax.set_ylabel("crossfall [%]\n(+ = left side lower)", color="tab:green")
    ax.set_ylim(*_symmetric(crossfall_pct))
    ax.axhline(0.0, color="0.6", lw=0.6)
    twin = ax.twinx()
    twin.plot(u, curvature_1_km[::every], color="tab:purple", lw=1.4)
    twin.set_ylabel("curvature [1/km]\n(+ = curving left)", color="tab:purple")
    twin.set_ylim(*_symmetric(curvature_1_km))
    for start, end, kappa in spans:
        ax.text(
            (start + end) / 2,
            0.5,
            piece_name(kappa).replace("-hand curve", "-hand\ncurve"),
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="center",
            fontsize=8,
            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 1.5},
        )


def _heights_panel(ax, table: pd.DataFrame, every: int) -> None:
    u = table["u_m"].to_numpy()[::every]
    for side, colour in (("left", "tab:blue"), ("right", "tab:red")):
        heights = 1000 * table[f"{side}_m"].to_numpy()[::every]
        ax.plot(u, heights, color=colour, lw=0.6, label=f"{side} wheel path")
    ax.set_ylabel("height above the\ncrossfall plane [mm]")
    ax.legend(loc="lower right", fontsize=8, ncol=2)


def _forces_panel(ax, table: pd.DataFrame, labels, spacing_m: float, every: int) -> None:
    u_all = table["u_m"].to_numpy()
    length = u_all[-1] - u_all[0]
    smooth = int(round(SMOOTH_M / spacing_m)) if length >= 20 * SMOOTH_M else 0
    for label in labels:
        name, colour = WHEEL_STYLE.get(label, (label, None))
        force = table[f"Fz_{label}_N"].to_numpy() / 1000.0
        if smooth > 1:
            ax.plot(u_all[::every], force[::every], color=colour, lw=0.4, alpha=0.25)
            half = smooth // 2
            mean = _moving_average(force, smooth)[half : force.size - half]
            ax.plot(
                u_all[half : force.size - half][::every],
                mean[::every],
                color=colour,
                lw=1.5,
                label=f"{name} ({SMOOTH_M:g} m mean)",
            )
        else:
            ax.plot(u_all[::every], force[::every], color=colour, lw=1.2, label=name)
    ax.set_ylabel("vertical tyre force [kN]")
    ax.legend(loc="upper right", fontsize=8, ncol=2)


def save_figure(
    path: Path,
    table: pd.DataFrame,
    labels: tuple[str, ...],
    spacing_m: float,
    title: str,
    text: str,
) -> Path:
    """Three panels along u (geometry, heights, tyre forces) and the text box; written
    atomically as PNG."""
    fig = plt.figure(figsize=(14, 9.5))
    grid = fig.add_gridspec(3, 2, width_ratios=(4.2, 1.35), height_ratios=(1.0, 0.8, 1.5))
    geometry = fig.add_subplot(grid[0, 0])
    heights = fig.add_subplot(grid[1, 0], sharex=geometry)
    forces = fig.add_subplot(grid[2, 0], sharex=geometry)
    every = max(1, -(-len(table) // MAX_POINTS))
    spans = curve_spans(table["u_m"].to_numpy(), table["curvature_1_m"].to_numpy())
    _shade((geometry, heights, forces), spans)
    _geometry_panel(geometry, table, spans, every)
    _heights_panel(heights, table, every)
    _forces_panel(forces, table, labels, spacing_m, every)
    forces.set_xlabel("u along the CRG reference line [m]")
    for ax in (geometry, heights):
        ax.tick_params(labelbottom=False)
    geometry.set_xlim(table["u_m"].iloc[0], table["u_m"].iloc[-1])
    box = fig.add_subplot(grid[:, 1])
    box.axis("off")
    box.text(0.0, 1.0, text, va="top", ha="left", family="monospace", fontsize=8.3)
    fig.suptitle(title, fontsize=12)
    fig.tight_layout()
    try:
        return save_figure_atomically(fig, path, DPI)
    finally:
        plt.close(fig)
