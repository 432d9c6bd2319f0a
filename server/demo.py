"""`pdq-demo`: the README's main job.

Until the Zenoh server and the haptic client land, it runs the compiled PDQ solver along the
paper's circle path (section III) for the paper's robot and prints what it measured.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .metrics import percentiles_us
from .paths import circle
from .robot import load_robot
from .solver import IkSolver, SolveStatus

DEFAULT_ROBOT = Path(__file__).resolve().parent.parent / "robots" / "paper3.toml"


def build_parser() -> argparse.ArgumentParser:
    """Flags of `pdq-demo`."""
    p = argparse.ArgumentParser(prog="pdq-demo", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT,
                   help="robot file (TOML); default: the paper's 3 x 55 mm robot in robots/paper3.toml")
    p.add_argument("--step-mm", type=float, default=0.01, help="path step, mm (default: the paper's 0.01)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-demo`."""
    args = build_parser().parse_args(argv)
    robot = load_robot(args.robot)
    print(f"robot {robot.robot_id}: {robot.n_sections} sections, {robot.total_length_mm:g} mm", file=sys.stderr)
    t0 = time.perf_counter()
    solver = IkSolver(robot)
    how = "compiled" if solver.build_info.compiled else "loaded from cache"
    print(f"solver {how} in {time.perf_counter() - t0:.2f} s: {solver.build_info.library_path}", file=sys.stderr)
    path = circle(robot.total_length_mm, args.step_mm)
    poses = np.ascontiguousarray(path.poses())
    times = np.empty(len(poses))
    errors = np.empty((len(poses), 2))
    converged = 0
    start = time.perf_counter()
    for k, pose in enumerate(poses):
        t = time.perf_counter()
        r = solver.solve(pose)
        times[k] = time.perf_counter() - t
        errors[k] = (r.position_error_mm, r.orientation_error_rad)
        converged += r.status == SolveStatus.OK
        if k % 2000 == 0:
            print(f"\r  {k}/{len(poses)} steps", end="", file=sys.stderr, flush=True)  # progress
    wall = time.perf_counter() - start
    pc = percentiles_us(times * 1e6)
    print("\r" + " " * 40 + "\r", end="", file=sys.stderr)
    print(f"circle, radius {0.12 * robot.total_length_mm:.1f} mm at z = {0.9 * robot.total_length_mm:.1f} mm, "
          f"{len(poses)} steps of {args.step_mm} mm")
    print(f"  frequency {len(poses) / wall / 1e3:.1f} kHz (Eq. 13; the paper: 1.23 kHz)")
    print(f"  per solve p50 {pc['p50']:.2f} us, p99 {pc['p99']:.2f} us, max {pc['max']:.1f} us")
    print(f"  converged {converged}/{len(poses)}; tip error max {errors[:, 0].max():.2e} mm, "
          f"mean {errors[:, 0].mean():.2e} mm; orientation error max {errors[:, 1].max():.2e} rad")
    return 0 if converged == len(poses) else 1


if __name__ == "__main__":
    sys.exit(main())
