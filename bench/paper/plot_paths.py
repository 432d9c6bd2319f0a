"""The target paths in 3D with PDQ backbones sampled along each run (the paper's Fig. 2, Fig. 3 left)."""

from __future__ import annotations

import numpy as np

from pdqik.bench.paper.plan import PDQ, PLAN_PATHS, PaperResults
from pdqik.bench.paper.plotting import pyplot
from pdqik.bench.paper.tables import find
from pdqik.common import target_paths as paths
from pdqik.server.core.kinematics import backbone_points
from pdqik.server.core.robot import uniform_robot

PRIMITIVE_COLOUR, COMPLEX_COLOUR = "tab:orange", "black"  # as in the paper's Fig. 3
SECTION_COLOURS = (
    "tab:blue",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:gray",
    "tab:olive",
    "tab:cyan",
    "navy",
    "darkgreen",
    "maroon",
)


def path_colour(name: str) -> str:
    """Orange for the primitive paths, black for the complex ones (the paper's Fig. 3)."""
    return PRIMITIVE_COLOUR if name in paths.PRIMITIVE_PATH_NAMES else COMPLEX_COLOUR


def _draw_backbones(ax, robot, configs: np.ndarray) -> None:
    for config in configs:
        for i, arc in enumerate(backbone_points(robot, config, samples_per_section=12)):
            ax.plot(arc[:, 0], arc[:, 1], arc[:, 2], color=SECTION_COLOURS[i % 12], lw=1.0)


def _panel(ax, results: PaperResults, robot, name: str) -> None:
    length = robot.total_length_mm
    points = results.path_points[(robot.n_sections, name)]
    ax.plot(points[:, 0], points[:, 1], points[:, 2], color=path_colour(name), lw=1.6)
    configs = results.backbones.get((robot.n_sections, name, *PDQ))
    if configs is not None:
        _draw_backbones(ax, robot, configs)
    summary = find(results, robot.n_sections, name, PDQ)
    ax.set_title(f"{name}\nPDQ: {summary.outcome if summary else 'not run'}", fontsize=9)
    ax.set_xlim(-0.5 * length, 0.5 * length)
    ax.set_ylim(-0.5 * length, 0.5 * length)
    ax.set_zlim(0.0, length)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("x / mm")
    ax.set_ylabel("y / mm")
    ax.set_zlabel("z / mm")


def paths_figure(results: PaperResults, sections: int):
    """The plan's paths of one robot in 3D, with PDQ backbones sampled along each run."""
    plt = pyplot()
    robot = uniform_robot(sections)
    fig = plt.figure(figsize=(15, 9.5))
    for k, name in enumerate(PLAN_PATHS):
        if (sections, name) in results.path_points:
            _panel(fig.add_subplot(2, 3, k + 1, projection="3d"), results, robot, name)
    fig.suptitle(
        f"Target paths ({sections} x 55 mm sections) with PDQ backbones sampled along "
        "each run (colour = section, base to tip)"
    )
    fig.tight_layout()
    return fig
