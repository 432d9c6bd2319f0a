"""What every plot of the report shares: matplotlib on the Agg backend, the colours of the
variants, and saving one figure as PNG (for the report) and SVG (vector, for papers and zooming)."""

from __future__ import annotations

import math
from pathlib import Path

from pdqik.bench.errors import PlotError
from pdqik.bench.paper.plan import DIV, DLS, IJ, PDQ, SQP_HTM
from pdqik.server.core.algorithms import LABELS

FORMATS = ("png", "svg")
DPI = 110
VARIANT_STYLE = {  # (colour, legend label) per (algorithm, constraint)
    PDQ: ("tab:blue", "PDQ"),
    IJ: ("tab:red", LABELS[IJ[0]]),
    DLS: ("tab:orange", LABELS[DLS[0]]),
    SQP_HTM: ("tab:purple", LABELS[SQP_HTM[0]]),
    DIV: ("tab:green", "PDQ, division (Eq. 16)"),
}
PAPER_COLOUR = "0.55"  # the paper's values: grey beside ours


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
            "matplotlib is not installed, so the plots cannot be drawn; install it "
            "with pip install 'matplotlib>=3.8', or pass --no-plots"
        ) from exc
    return plt


def save_figure(fig, out_dir: Path, stem: str) -> list[Path]:
    """Writes ``<stem>.png`` and ``<stem>.svg`` and closes the figure; returns the files.

    Dense data should be drawn with ``rasterized=True``: the SVG keeps axes and text as vectors
    and embeds those artists as an image, so a trace of 100,000 steps stays a small file. The
    SVG carries no date, so that a rerun with the same numbers writes the same file.
    """
    plt = pyplot()
    written = []
    for suffix in FORMATS:
        target = out_dir / f"{stem}.{suffix}"
        metadata = {"Date": None} if suffix == "svg" else None
        fig.savefig(target, dpi=DPI, metadata=metadata)
        fig.set_layout_engine("none")  # keep the first layout: solving it again costs a second
        written.append(target)
    plt.close(fig)
    return written


def plain_log_ticks(axis) -> None:
    """Log-axis ticks labelled as plain numbers (2, 5, 10, 20, ...), as many as the span allows.

    Call it after the data are drawn. Matplotlib labels minor ticks of an axis spanning one or
    two decades in 3 x 10^0 style, which overlap on a narrow panel.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    low, high = sorted(abs(v) for v in axis.get_view_interval())
    decades = math.log10(high / low) if low > 0 else math.inf
    subs = (1.0, 2.0, 3.0, 5.0) if decades < 1.2 else (1.0, 2.0, 5.0) if decades <= 2.5 else (1.0,)
    axis.set_major_locator(LogLocator(base=10.0, subs=subs))
    axis.set_major_formatter(FuncFormatter(lambda value, _pos: f"{value:g}"))
    axis.set_minor_formatter(NullFormatter())


def log_axis(ax, which: str = "y") -> None:
    """A log scale without minor ticks, labelled 1e-05: panels spanning ten decades otherwise
    lay out (and typeset as mathtext) hundreds of tick labels, most of their drawing time."""
    from matplotlib.ticker import FuncFormatter, NullLocator

    getattr(ax, f"set_{which}scale")("log")
    axis = getattr(ax, f"{which}axis")
    axis.set_minor_locator(NullLocator())
    axis.set_major_formatter(FuncFormatter(lambda value, _pos: f"{value:.0e}"))


def logit_axis(ax) -> None:
    """A logit y scale with ticks at 0.001 ... 0.5 ... 0.9999, labelled as plain shares."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    ax.set_yscale("logit")
    ax.yaxis.set_major_locator(FixedLocator([1e-4, 1e-3, 0.01, 0.1, 0.5, 0.9, 0.99, 0.999, 0.9999]))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(FuncFormatter(lambda value, _pos: f"{value:g}"))


def ratio_label(value: float) -> str:
    """ours/paper over a pair of bars: x2143, x240, x1.3, x0.77, x2e-06."""
    size = abs(value)
    if 1.0 <= size < 1e6:
        return f"x{value:.0f}" if size >= 100 else f"x{value:.2g}"
    return f"x{value:.2g}" if 0.01 <= size < 1.0 else f"x{value:.0e}"
