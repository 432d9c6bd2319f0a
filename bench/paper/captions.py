"""The report's figure section: each plot (PNG, with its SVG linked) under a caption that says
what it shows and how to read it."""

from __future__ import annotations

from pathlib import Path

# File-stem prefix -> caption; the first matching prefix wins.
CAPTIONS = (
    (
        "paths_3d",
        "The plan's paths in 3D with PDQ backbones sampled along each run (the paper's Fig. 2 "
        "and Fig. 3 left); colour = section, base to tip.",
    ),
    (
        "fig4_pdq_vs_ij",
        "The paper's Fig. 4: PDQ (blue) against the paper's IJ (pinv-jacobian, red), with damped "
        "least squares (orange) and the SQP on the HTM model (purple) beside them: median "
        "frequency over repetitions (top) and mean tip error (bottom) per robot and path, from the "
        "same run. A run that did not converge would be hatched and marked DNC.",
    ),
    (
        "fig3_density",
        "The paper's Fig. 3 (right): left, how many of the tip orientations tried "
        "the robot reaches at each point of the plane z = 0.9 L (it thins out towards the workspace "
        "boundary); right, sampled configurations with the tip in that slab. Dashed and dotted: the "
        "workspace radius with the tip along Z0 and with the orientation free. See *Choices: Fig. 3*.",
    ),
    (
        "ours_vs_paper",
        "This run's values (colour) beside the paper's (grey) for the 3-section robot, "
        "with ours/paper over each pair; log axes. SBS: our SBS² (without the first step where the "
        "path starts on the Z axis) against the paper's value scaled to this run's step.",
    ),
    (
        "solve_time_trace",
        "The solve time of every step of the first PDQ repetition, against the "
        "run's clock. The circled steps, ten times the median and more, are the process being "
        "preempted; they are the max of nearly every table row (see *Solve-time spikes*).",
    ),
    (
        "solve_time_cdf",
        "The distribution of every solve time of every repetition, per variant: "
        "log time axis, logit probability axis (the median and the last step in ten thousand both "
        "readable).",
    ),
    (
        "errors_along_path",
        "Tip error and the largest orientation angle error of every step along "
        "each path (first repetition; the others repeat it), with the feasibility thresholds dashed. "
        "The complex path aimed at (0, 0, L) leaves them early.",
    ),
)


def caption(stem: str) -> str:
    """The caption of a plot file stem (empty for an unknown one)."""
    return next((text for prefix, text in CAPTIONS if stem.startswith(prefix)), "")


def plots_section(plot_files: list[Path]) -> list[str]:
    """Markdown: every PNG under its caption, with a link to the SVG beside it."""
    if not plot_files:
        return []
    svgs = {p.stem for p in plot_files if p.suffix == ".svg"}
    lines = ["## Plots", ""]
    for png in (p for p in plot_files if p.suffix == ".png"):
        vector = f" ([SVG]({png.stem}.svg))" if png.stem in svgs else ""
        lines += [f"### {png.stem}", "", f"![{png.stem}]({png.name}){vector}", "", caption(png.stem), ""]
    return lines
