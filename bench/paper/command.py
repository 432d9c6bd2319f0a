"""`pdq-bench paper`: the paper's evaluation (Section III) reproduced, with its values beside ours.

    pdq-bench paper --quick --out /tmp/paper-quick     # about 1-2 min: checks the whole pipeline
    pdq-bench paper --out /tmp/paper-full              # the paper's setting, 3-12 sections: long

Writes report.md (Tables I-IV, Fig. 4 data, targets, choices), runs.csv, results.json,
run_info.json, PNG and SVG plots and raw/ (every run's per-step data, .npz) into the folder, and
prints the headline figures. `python -m pdqik.bench.paper.publish DIR docs/paper` copies a full
run's report into the repository.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path

from pdqik.bench.errors import BenchError, BenchOptionsError
from pdqik.bench.paper.density import DensityOptions
from pdqik.bench.paper.evaluation import EvaluationOptions
from pdqik.bench.paper.plan import QUICK, PaperConfig, run_plan
from pdqik.bench.paper.rawdata import RAW_DIR_NAME
from pdqik.bench.paper.report import REPORT_NAME, write_report
from pdqik.bench.paper.text import target_rows
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK
from pdqik.common.progress import Progress

_log = logging.getLogger("pdqik.bench")

DEFAULT_OUT = "paper-report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench paper`."""
    parser.description = __doc__
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    add = parser.add_argument
    add(
        "--quick",
        action="store_true",
        help="coarse run that finishes in a minute or two: 0.5 mm steps, 2 repetitions, 3-7 "
        "sections, the complex path aimed at (0, 0, L) on 3 sections only, a small Fig. 3 "
        "map (default: the paper's 0.01 mm, 20 repetitions, 3-12 sections; about 50 min)",
    )
    add(
        "--out",
        type=Path,
        default=Path(DEFAULT_OUT),
        metavar="DIR",
        help=f"report folder, created if missing (default: ./{DEFAULT_OUT})",
    )
    add(
        "--sections",
        type=int,
        nargs="+",
        metavar="N",
        help="robots to evaluate, by number of 55 mm sections, 1-32 (default: 3-12; quick: 3-7)",
    )
    add(
        "--step-mm",
        type=float,
        metavar="MM",
        help="spacing of the path points, mm (default 0.01, the paper's; quick 0.5)",
    )
    add(
        "--repetitions",
        type=int,
        metavar="R",
        help="runs per method and path (default 20, the paper's; quick 2)",
    )
    add(
        "--time-cap-s",
        type=float,
        metavar="S",
        help="wall-clock limit of one run, s; a run past it is reported as 'did not converge' "
        "(default 600; quick 20)",
    )
    add(
        "--aim-at-repetitions",
        type=int,
        metavar="R",
        help="runs of the complex path aimed at (0, 0, L), the paper's wording, which leaves the "
        "workspace; its errors repeat exactly (default 1)",
    )
    add(
        "--density-grid",
        type=int,
        metavar="G",
        help="Fig. 3 maps: grid points per axis (default 41; quick 17)",
    )
    add(
        "--density-starts",
        type=int,
        metavar="K",
        help="Fig. 3 distinct-solution count: random starts per grid point (default 32; quick 6)",
    )
    add(
        "--density-directions",
        type=int,
        metavar="K",
        help="Fig. 3 map: tip directions tried per grid point (default 32; quick 12)",
    )
    add("--no-density", action="store_true", help="skip the Fig. 3 map")
    add("--seed", type=int, default=0, help="seed of the Fig. 3 random starts (default 0)")
    add("--no-plots", action="store_true", help="write no plots (no matplotlib needed)")
    add(
        "--no-raw",
        action="store_true",
        help=f"write no per-step data ({RAW_DIR_NAME}/*.npz; a full run's is about 2 GB)",
    )
    add("--quiet", action="store_true", help="no progress bar (drawn only on a terminal anyway)")


def _evaluation(base: EvaluationOptions, args: argparse.Namespace) -> EvaluationOptions:
    changes = {
        k: v for k, v in (("repetitions", args.repetitions), ("time_cap_s", args.time_cap_s)) if v is not None
    }
    return dataclasses.replace(base, **changes)


def _density(base: DensityOptions | None, args: argparse.Namespace) -> DensityOptions | None:
    if args.no_density:
        return None
    base = base or DensityOptions()
    changes = {
        k: v
        for k, v in (
            ("grid_points", args.density_grid),
            ("starts", args.density_starts),
            ("directions", args.density_directions),
            ("seed", args.seed),
        )
        if v is not None
    }
    return dataclasses.replace(base, **changes)


def config_from_args(args: argparse.Namespace) -> PaperConfig:
    """The run's configuration: --quick or the paper's, with the flags given on top.

    Raises:
        BenchOptionsError: a flag's value is outside its allowed range (the message says which).
    """
    base = QUICK if args.quick else PaperConfig()
    if args.sections is not None and not all(1 <= n <= 32 for n in args.sections):
        raise BenchOptionsError(f"--sections {args.sections}: every value must be in 1..32")
    if args.step_mm is not None and not 0.001 <= args.step_mm <= 10.0:
        raise BenchOptionsError(f"--step-mm {args.step_mm}: allowed 0.001..10 mm (the paper: 0.01)")
    try:
        return dataclasses.replace(
            base,
            evaluation=_evaluation(base.evaluation, args),
            density=_density(base.density, args),
            sections=base.sections if args.sections is None else tuple(dict.fromkeys(args.sections)),
            step_mm=base.step_mm if args.step_mm is None else args.step_mm,
            aim_at_repetitions=(
                base.aim_at_repetitions if args.aim_at_repetitions is None else args.aim_at_repetitions
            ),
        )
    except BenchError as exc:  # an option's own range check: a usage error like the ones above
        raise BenchOptionsError(str(exc)) from None


# (flag, attribute) of every option, in --help order, for the command line the report shows
_FLAGS = (
    ("--quick", "quick"),
    ("--out", "out"),
    ("--sections", "sections"),
    ("--step-mm", "step_mm"),
    ("--repetitions", "repetitions"),
    ("--time-cap-s", "time_cap_s"),
    ("--aim-at-repetitions", "aim_at_repetitions"),
    ("--density-grid", "density_grid"),
    ("--density-starts", "density_starts"),
    ("--density-directions", "density_directions"),
    ("--no-density", "no_density"),
    ("--seed", "seed"),
    ("--no-plots", "no_plots"),
    ("--no-raw", "no_raw"),
)


def command_line(args: argparse.Namespace) -> str:
    """The `pdq-bench paper` command that gives ``args`` (the defaults left out)."""
    words = ["pdq-bench", "paper"]
    for flag, name in _FLAGS:
        value = getattr(args, name, None)
        if value is True:
            words.append(flag)
        elif value not in (None, False) and not (name == "seed" and value == 0):
            words += [flag, *map(str, value if isinstance(value, list) else [value])]
    return " ".join(words)


def run(args: argparse.Namespace) -> int:
    """Runs the evaluation, writes the report folder and prints the headline figures.

    Raises:
        BenchOptionsError: a flag's value is outside its allowed range (a usage error).
    """
    config = config_from_args(args)
    try:
        bar = Progress(None, "pdq-bench paper", unit="solve", enabled=not args.quiet)
        raw_dir = None if args.no_raw else args.out / RAW_DIR_NAME
        results = run_plan(config, bar, raw_dir)
        bar.close()
        results = dataclasses.replace(results, command=command_line(args))
        written = write_report(results, args.out, plots=not args.no_plots)
    except (BenchError, OSError) as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    print(
        f"pdq-bench paper ({config.label}): {results.elapsed_s:.1f} s; report in "
        f"{args.out / REPORT_NAME} ({len(written)} files)"
    )
    for target, measured, met in target_rows(results):
        print(f"  {target}: {measured} [{met}]")
    return EXIT_OK
