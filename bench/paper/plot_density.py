"""Fig. 3 (right) of the paper: feasible solutions over the X-Y plane at 90 % height, two panels.

Left: feasible tip orientations per point (``orientation_map.py``), which thins out towards the
workspace boundary as the paper's map does. Right: sampled configurations whose tip lies in the
slab (position only). The distinct-solution count with the tip along Z0 is nearly flat (two
almost everywhere) and is given in the report's numbers instead.
"""

from __future__ import annotations

import math

import numpy as np

from pdqik.bench.paper.plan import COMPLEX, PaperResults, build_path
from pdqik.bench.paper.plot_paths import path_colour
from pdqik.bench.paper.plotting import pyplot
from pdqik.common import target_paths as paths
from pdqik.server.core.robot import uniform_robot


def _overlay_paths(ax, sections: int) -> None:
    length = uniform_robot(sections).total_length_mm
    for name in (*paths.PRIMITIVE_PATH_NAMES, COMPLEX):
        xyz = build_path(name, length, 0.25).positions_mm
        ax.plot(xyz[:, 0], xyz[:, 1], color=path_colour(name), lw=0.9)


def _reach_circles(ax, density) -> None:
    angle = np.linspace(0.0, 2.0 * math.pi, 361)
    for radius, style, label in (
        (density.pose_reach_mm, "--", "reach, tip along Z0"),
        (density.position_reach_mm, ":", "reach, orientation free"),
    ):
        ax.plot(
            radius * np.cos(angle),
            radius * np.sin(angle),
            style,
            color="white",
            lw=1.0,
            label=f"{label}: {radius:.1f} mm",
        )


def _panels(density) -> tuple[tuple[np.ndarray, str, str], ...]:
    return (
        (
            density.orientations,
            f"feasible tip orientations of {density.directions} tried per point\n"
            f"(directions within {density.cone_deg:g} deg of Z0)",
            "orientations",
        ),
        (
            density.configurations,
            "sampled configurations with the tip in the slab 0.9 L +- 1 % L\n"
            "(position only, orientation free)",
            "configurations per cell",
        ),
    )


def density_figure(results: PaperResults):
    """The two panels of the Fig. 3 map, or None when the map was not computed."""
    density = results.density
    if density is None:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2), layout="constrained")
    half = 0.5 * density.spacing_mm()
    extent = (
        density.x_mm[0] - half,
        density.x_mm[-1] + half,
        density.y_mm[0] - half,
        density.y_mm[-1] + half,
    )
    for ax, (data, title, unit) in zip(axes, _panels(density), strict=True):
        image = ax.imshow(data, origin="lower", extent=extent, cmap="viridis", interpolation="nearest")
        fig.colorbar(image, ax=ax, shrink=0.85, label=unit)
        _overlay_paths(ax, density.sections)
        _reach_circles(ax, density)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x / mm")
        ax.set_ylabel("y / mm")
        ax.set_aspect("equal")
        ax.legend(loc="lower left", fontsize=7, framealpha=0.6)
    fig.suptitle(
        f"Feasible solutions over the X-Y plane at z = 0.9 L = {density.z_mm:.1f} mm "
        f"({density.sections} sections); primitive paths orange, complex path black"
    )
    return fig
