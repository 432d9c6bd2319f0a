"""Every plot of the report, PNG and SVG each (``plotting.save_figure``), in the report's order:

the paths in 3D (Fig. 2-3 left), Fig. 4, the Fig. 3 map, ours against the paper's values, the
solve-time trace and CDF per path, and the errors along each path.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from pdqik.bench.paper.plan import IJ, PDQ, PaperResults, plot_sections
from pdqik.bench.paper.plot_density import density_figure
from pdqik.bench.paper.plot_errors import errors_figure
from pdqik.bench.paper.plot_fig4 import fig4_figure
from pdqik.bench.paper.plot_paper import paper_figure
from pdqik.bench.paper.plot_paths import paths_figure
from pdqik.bench.paper.plot_timing import cdf_figure, trace_figure
from pdqik.bench.paper.plotting import pyplot, save_figure

__all__ = ["figures", "plot_all", "pyplot"]  # pyplot: other benchmarks draw with the same Agg set-up


def figures(results: PaperResults) -> list[tuple[str, Callable]]:
    """(file stem, figure builder) of every plot, in order; a builder returns None to skip."""
    n = plot_sections(results.config)
    paper_range = tuple(k for k in results.config.sections if k <= 6)
    beyond = tuple(k for k in results.config.sections if k > 6)
    span = f"{beyond[0]}_to_{beyond[-1]}" if len(beyond) > 1 else "".join(map(str, beyond))
    return [
        (f"paths_3d_{n}_sections", lambda: paths_figure(results, n)),
        ("fig4_pdq_vs_ij", lambda: fig4_figure(results, paper_range) if paper_range else None),
        (f"fig4_pdq_vs_ij_{span}", lambda: fig4_figure(results, beyond) if beyond else None),
        ("fig3_density", lambda: density_figure(results)),
        ("ours_vs_paper_pdq_3_sections", lambda: paper_figure(results, PDQ)),
        ("ours_vs_paper_ij_3_sections", lambda: paper_figure(results, IJ)),
        (f"solve_time_trace_{n}_sections", lambda: trace_figure(results)),
        (f"solve_time_cdf_{n}_sections", lambda: cdf_figure(results)),
        (f"errors_along_path_{n}_sections", lambda: errors_figure(results)),
    ]


def plot_all(results: PaperResults, out_dir: Path) -> list[Path]:
    """Draws every plot the results allow, one at a time; returns the files (PNG, SVG, ...).

    Raises:
        PlotError: matplotlib is not installed.
    """
    written: list[Path] = []
    for stem, build in figures(results):
        fig = build()
        if fig is not None:
            written += save_figure(fig, out_dir, stem)
    return written
