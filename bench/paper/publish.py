"""Copies a full run of `pdq-bench paper` into the repository (docs/paper/), so that a reader sees
the results without a 50-minute run.

    pdq-bench paper --out /tmp/paper-full
    python -m pdqik.bench.paper.publish /tmp/paper-full docs/paper

The run's report already names its command, commit and machine (its header is written from
``run_info.json``). This step checks that the folder holds a finished full run of a committed
tree, that every figure the report shows is there, and copies the report, its data files and
its figures (PNG and SVG); the raw per-step data stays behind (about 3 GB). Files of an earlier
publication that the new run does not write are removed, so the folder is one run.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

from pdqik.bench.errors import BenchError, PublishError
from pdqik.bench.paper.report import CSV_NAME, INFO_NAME, JSON_NAME, REPORT_NAME
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK

DATA_FILES = (REPORT_NAME, JSON_NAME, INFO_NAME, CSV_NAME)
FIGURE_SUFFIXES = (".png", ".svg")
_LINK = re.compile(r"\]\(([^)\s]+\.(?:png|svg))\)")


def _run_info(run_dir: Path) -> dict:
    try:
        return json.loads((run_dir / INFO_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise PublishError(
            f"{run_dir / INFO_NAME}: cannot read it ({exc}); is {run_dir} a run folder?"
        ) from exc


def check_run(run_dir: Path, allow_quick: bool = False, allow_dirty: bool = False) -> list[Path]:
    """The files to publish from ``run_dir``, after checking that it may be published.

    Raises:
        PublishError: a data file or a linked figure is missing, the run is a quick one (unless
            ``allow_quick``), or it ran from a tree with uncommitted changes (unless
            ``allow_dirty``), so that its commit would not identify the code.
    """
    info = _run_info(run_dir)
    label = info.get("config", {}).get("label")
    if label != "full" and not allow_quick:
        raise PublishError(f"{run_dir} holds a {label!r} run; publish a full run (no --quick).")
    git = str(info.get("machine", {}).get("git", "unknown"))
    if (git.endswith("-dirty") or git == "unknown") and not allow_dirty:
        raise PublishError(
            f"{run_dir} ran from git {git!r}: commit the code and run again, so that the report's "
            "commit identifies what produced it."
        )
    missing = [name for name in DATA_FILES if not (run_dir / name).is_file()]
    report = (run_dir / REPORT_NAME).read_text(encoding="utf-8") if REPORT_NAME not in missing else ""
    missing += [link for link in _LINK.findall(report) if not (run_dir / link).is_file()]
    if missing:
        raise PublishError(f"{run_dir} lacks {', '.join(missing)}; was the run finished?")
    figures = sorted(p for p in run_dir.iterdir() if p.suffix in FIGURE_SUFFIXES)
    return [run_dir / name for name in DATA_FILES] + figures


def publish(run_dir: Path, dest: Path, allow_quick: bool = False, allow_dirty: bool = False) -> list[Path]:
    """Copies the run's report, data files and figures into ``dest``; returns the files written."""
    sources = check_run(run_dir, allow_quick, allow_dirty)
    dest.mkdir(parents=True, exist_ok=True)
    names = {p.name for p in sources}
    for old in dest.iterdir():
        if (
            old.is_file()
            and old.name not in names
            and (old.suffix in FIGURE_SUFFIXES or old.name in DATA_FILES)
        ):
            old.unlink()  # a figure of an earlier publication that this run does not draw
    return [Path(shutil.copy2(source, dest / source.name)) for source in sources]


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m pdqik.bench.paper.publish RUN_DIR [DEST]``; returns the exit code
    (pdqik.common.cli)."""
    parser = argparse.ArgumentParser(prog="python -m pdqik.bench.paper.publish", description=__doc__)
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("run_dir", type=Path, help="the --out folder of a full `pdq-bench paper` run")
    parser.add_argument("dest", type=Path, nargs="?", default=Path("docs/paper"), help="default: docs/paper")
    parser.add_argument("--allow-quick", action="store_true", help="publish a --quick run (for trying it)")
    parser.add_argument("--allow-dirty", action="store_true", help="publish a run of uncommitted code")
    args = parser.parse_args(argv)
    try:
        written = publish(args.run_dir, args.dest, args.allow_quick, args.allow_dirty)
    except (BenchError, OSError) as exc:  # the run folder is not one to publish: exit 1
        print(f"publish: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    size_mb = sum(p.stat().st_size for p in written) / 1e6
    print(f"publish: {len(written)} files, {size_mb:.1f} MB, into {args.dest}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
