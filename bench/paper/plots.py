"""PNG plots of the paper's evaluation: the paths with sampled backbones (Fig. 2-3 left), the
PDQ vs IJ bars (Fig. 4) and the feasible-solution map (Fig. 3 right). Matplotlib, Agg backend."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pdqik.bench.errors import PlotError
from pdqik.bench.paper.plan import COMPLEX, IJ, PDQ, PLAN_PATHS, PaperResults, build_path
from pdqik.bench.paper.tables import find
from pdqik.common import target_paths as paths
from pdqik.server.core.kinematics import backbone_points
from pdqik.server.core.robot import uniform_robot

PRIMITIVE_COLOUR, COMPLEX_COLOUR = "tab:orange", "black"  # as in the paper's Fig. 3
_SECTION_COLOURS = (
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


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed).

    Raises:
        PlotError: matplotlib is not installed.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotError(
            "matplotlib is not installed, so the PNG plots cannot be drawn; install it "
            "with pip install 'matplotlib>=3.8', or pass --no-plots"
        ) from exc
    return plt


def _draw_backbones(ax, robot, configs: np.ndarray) -> None:
    for config in configs:
        for i, arc in enumerate(backbone_points(robot, config, samples_per_section=12)):
            ax.plot(arc[:, 0], arc[:, 1], arc[:, 2], color=_SECTION_COLOURS[i % 12], lw=1.0)


def plot_paths_3d(results: PaperResults, out_dir: Path, sections: int = 3) -> Path:
    """The six plan paths of one robot in 3D, with PDQ backbones sampled along each run."""
    plt = pyplot()
    robot = uniform_robot(sections)
    length = robot.total_length_mm
    fig = plt.figure(figsize=(15, 9.5))
    for k, name in enumerate(PLAN_PATHS):
        ax = fig.add_subplot(2, 3, k + 1, projection="3d")
        points = results.path_points.get((sections, name))
        if points is None:
            continue
        colour = PRIMITIVE_COLOUR if name in paths.PRIMITIVE_PATH_NAMES else COMPLEX_COLOUR
        ax.plot(points[:, 0], points[:, 1], points[:, 2], color=colour, lw=1.6)
        configs = results.backbones.get((sections, name, *PDQ))
        if configs is not None:
            _draw_backbones(ax, robot, configs)
        summary = find(results, sections, name, PDQ)
        ax.set_title(f"{name}\nPDQ: {summary.outcome if summary else 'not run'}", fontsize=9)
        ax.set_xlim(-0.5 * length, 0.5 * length)
        ax.set_ylim(-0.5 * length, 0.5 * length)
        ax.set_zlim(0.0, length)
        ax.set_box_aspect((1.0, 1.0, 1.0))
        ax.set_xlabel("x / mm")
        ax.set_ylabel("y / mm")
        ax.set_zlabel("z / mm")
    fig.suptitle(
        f"Target paths ({sections} x 55 mm sections) with PDQ backbones sampled along "
        "each run (colour = section, base to tip)"
    )
    fig.tight_layout()
    target = out_dir / f"paths_3d_{sections}_sections.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def _bars(ax, results: PaperResults, sections: int, field: str, log: bool) -> None:
    """PDQ and IJ bars per primitive path; hatched where the run did not converge.

    Frequencies use a linear axis from 0 so that bar heights compare honestly; tip errors span
    decades and use a log axis whose floor is a decade below the smallest bar.
    """
    names = paths.PRIMITIVE_PATH_NAMES
    x = np.arange(len(names))
    shown = []
    for offset, variant, colour in ((-0.2, PDQ, "tab:blue"), (0.2, IJ, "tab:red")):
        for i, name in enumerate(names):
            s = find(results, sections, name, variant)
            if s is None:
                continue
            value = getattr(s, field)
            value = value if math.isfinite(value) and value > 0 else np.nan
            shown.append(value)
            ax.bar(
                x[i] + offset,
                value,
                width=0.38,
                color=colour,
                hatch=None if s.converged else "//",
                edgecolor="white" if s.converged else "black",
            )
            if not s.converged:
                ax.annotate(
                    "DNC",
                    (x[i] + offset, 0.0),
                    xycoords=("data", "axes fraction"),
                    rotation=90,
                    fontsize=7,
                    ha="center",
                    va="bottom",
                )
    ax.set_xticks(x, [n.replace("_", " ") for n in names], fontsize=8)
    finite = [v for v in shown if math.isfinite(v)]
    if log and finite:
        ax.set_yscale("log")
        ax.set_ylim(bottom=min(finite) / 10.0)
    elif finite:
        ax.set_ylim(bottom=0.0)


def plot_fig4(results: PaperResults, out_dir: Path, sections: tuple[int, ...], name: str) -> Path:
    """Fig. 4: PDQ (blue) vs IJ (red) mean frequency (top) and tip error (bottom) per robot."""
    plt = pyplot()
    fig, axes = plt.subplots(2, len(sections), figsize=(3.4 * len(sections) + 1, 6.5), squeeze=False)
    for col, n in enumerate(sections):
        letter = chr(ord("A") + n - 3) if 3 <= n <= 28 else str(n)
        _bars(axes[0, col], results, n, "frequency_hz", log=False)
        _bars(axes[1, col], results, n, "tip_error_mm_mean", log=True)
        axes[0, col].set_title(f"{letter}1: {n} sections, frequency / Hz", fontsize=9)
        axes[1, col].set_title(f"{letter}2: {n} sections, mean tip error / mm", fontsize=9)
    handles = [
        plt.Rectangle((0, 0), 1, 1, color="tab:blue"),
        plt.Rectangle((0, 0), 1, 1, color="tab:red"),
        plt.Rectangle((0, 0), 1, 1, facecolor="white", edgecolor="black", hatch="//"),
    ]
    fig.legend(handles, ["PDQ", "IJ", "did not converge (DNC)"], loc="upper right", fontsize=8)
    fig.suptitle("PDQ vs IJ (same run): median frequency over repetitions and mean tip error")
    fig.tight_layout(rect=(0, 0, 0.93, 0.95))
    target = out_dir / name
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def _overlay_paths(ax, sections: int) -> None:
    length = uniform_robot(sections).total_length_mm
    for name in (*paths.PRIMITIVE_PATH_NAMES, COMPLEX):
        xyz = build_path(name, length, 0.25).positions_mm
        colour = PRIMITIVE_COLOUR if name != COMPLEX else COMPLEX_COLOUR
        ax.plot(xyz[:, 0], xyz[:, 1], color=colour, lw=0.9)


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


def plot_density(results: PaperResults, out_dir: Path) -> Path | None:
    """Fig. 3 right: distinct feasible solutions (left) and sampled configurations (right)."""
    density = results.density
    if density is None:
        return None
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.8))
    half = 0.5 * density.spacing_mm()
    extent = (
        density.x_mm[0] - half,
        density.x_mm[-1] + half,
        density.y_mm[0] - half,
        density.y_mm[-1] + half,
    )
    panels = (
        (
            density.counts,
            f"distinct feasible solutions, tip along Z0\n({density.starts} random starts per point)",
        ),
        (
            density.configurations,
            "sampled configurations with the tip in the slab "
            "0.9 L +- 1 % L\n(position only, orientation free)",
        ),
    )
    for ax, (data, title) in zip(axes, panels, strict=False):
        image = ax.imshow(data, origin="lower", extent=extent, cmap="viridis", interpolation="nearest")
        fig.colorbar(image, ax=ax, shrink=0.85)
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
    fig.tight_layout()
    target = out_dir / "fig3_density.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def plot_all(results: PaperResults, out_dir: Path) -> list[Path]:
    """Every plot of the report; returns the files written."""
    written = []
    first = results.config.sections[0]
    written.append(plot_paths_3d(results, out_dir, 3 if 3 in results.config.sections else first))
    paper_range = tuple(n for n in results.config.sections if n <= 6)
    beyond = tuple(n for n in results.config.sections if n > 6)
    if paper_range:
        written.append(plot_fig4(results, out_dir, paper_range, "fig4_pdq_vs_ij.png"))
    if beyond:
        written.append(plot_fig4(results, out_dir, beyond, "fig4_pdq_vs_ij_7_to_12.png"))
    density = plot_density(results, out_dir)
    if density is not None:
        written.append(density)
    return written
