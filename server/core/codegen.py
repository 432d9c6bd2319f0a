"""Build once, run often: the symbolic PCC model in CasADi, generated to C with the solver
iteration, compiled by the system C compiler and cached on disk.

The cache key covers everything the machine code depends on: section lengths and bending limits,
the casadi version, the Python that writes the model, the driver source, the compiler and its
flags. A second start with the same key loads the cached library without compiling; a changed
geometry compiles a new one.
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from pdqik.server.core.errors import SolverBuildError
from pdqik.server.core.layout import c_defines
from pdqik.server.core.robot import RobotModel

CACHE_ENV = "PDQIK_CACHE_DIR"
CC_ENV = "CC"
CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-math-errno", "-std=gnu11")
#: The solver's four translation units are optimised across each other at link time.
SOLVER_CFLAGS = (*CFLAGS, "-flto")
# Rows of the division constraint (Eq. 16): the vector parts of the real and the dual part of
# q (x) qdes^-1. Their scalar parts follow from unit norm and r.d = 0: all 8 rows are redundant
# (and confuse the SQP), and this 6-row chart is valid wherever the relative rotation is < 180 deg.
CONSTRAINT_ROWS = (1, 2, 3, 5, 6, 7)
_BUILD_FORMAT = "pdqik-codegen-5"  # bump when the generated code's shape changes


@dataclass(frozen=True)
class BuildInfo:
    """Where the compiled solver came from.

    Attributes:
        library_path: The shared library loaded.
        key: The cache key (hex).
        compiled: True when this call compiled it, False when it came from the cache.
        compile_seconds: Time spent generating and compiling, s (0 when cached).
    """

    library_path: Path
    key: str
    compiled: bool
    compile_seconds: float


def cache_dir() -> Path:
    """The cache folder: $PDQIK_CACHE_DIR, else $XDG_CACHE_HOME/pdqik, else ~/.cache/pdqik."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pdqik"


def c_compiler() -> str:
    """The C compiler to use: $CC, else cc, gcc or clang on PATH.

    Raises:
        SolverBuildError: none found.
    """
    cc = os.environ.get(CC_ENV) or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise SolverBuildError(
            "no C compiler found (tried $CC, cc, gcc, clang); install one, e.g. "
            "'apt-get install gcc', or set CC to its path"
        )
    return cc


#: The hand-written driver (csrc/pdq_solver.h tells what each file holds).
DRIVER_FILES = (
    "pdq_solver.h",
    "pdq_step.c",
    "pdq_sqp.c",
    "pdq_jacobian.c",
    "pdq_restore.c",
    "pdq_continuation.c",
    "pdq_motion.c",
    "pdq_api.c",
)


def driver_sources() -> dict[str, str]:
    """The driver's files by name."""
    folder = resources.files("pdqik.server.core").joinpath("csrc")
    return {name: folder.joinpath(name).read_text(encoding="utf-8") for name in DRIVER_FILES}


def _driver_source() -> str:
    return "\n".join(driver_sources().values())


#: The Python that writes the model and the layout
MODEL_MODULES = ("codegen.py", "kinematics.py", "dual_quaternion.py", "htm_model.py", "layout.py")


def _model_source() -> str:
    folder = resources.files("pdqik.server.core")
    return "\n".join(folder.joinpath(name).read_text(encoding="utf-8") for name in MODEL_MODULES)


def build_key(robot: RobotModel, cc: str | None = None) -> str:
    """Cache key for a robot's compiled solver (hex, 20 characters): geometry, casadi version, the
    model-writing Python, the C driver, the compiler and its flags, the machine."""
    import casadi

    parts = [
        _BUILD_FORMAT,
        robot.geometry_key(),
        repr([(sec.tendons.count, sec.tendons.radius_mm, sec.tendons.offset_rad) for sec in robot.sections]),
        casadi.__version__,  # type: ignore[attr-defined]  # set in casadi/__init__.py; its stub omits it
        _model_source(),
        _driver_source(),
        cc or c_compiler(),
        " ".join(SOLVER_CFLAGS),
        platform.machine(),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]


def _functions(robot: RobotModel) -> list:
    """The generated model functions: three on the dual quaternion, each (x, qdes) -> (q, c, J), and
    the HTM model of the Jacobian baselines (htm_model.htm_function)."""
    import casadi as ca

    from pdqik.server.core.dual_quaternion import dq_conj, dq_mul, quat_conj, quat_mul
    from pdqik.server.core.htm_model import htm_function
    from pdqik.server.core.kinematics import chain_dq_symbolic

    nx = 2 * robot.n_sections
    x, qd = ca.SX.sym("x", nx), ca.SX.sym("qdes", 8)
    q = chain_dq_symbolic(x, robot.lengths_mm())
    qdl = [qd[k] for k in range(8)]
    # Subtraction keeps all 8 rows: the driver picks 6 of them per target (see csrc/pdq_sqp.c).
    sub = ca.vertcat(*[q[k] - qdl[k] for k in range(8)])
    div_q = dq_mul(q, dq_conj(qdl))  # Eq. 15; Eq. 16 asks its vector parts to vanish
    div = ca.vertcat(*[div_q[k] for k in CONSTRAINT_ROWS])
    # The restoration's pose error, position (mm) and twice the vector part of the relative rotation (rad).
    pos = quat_mul([2 * v for v in q[4:8]], quat_conj(q[0:4]))[1:4]
    pos_d = quat_mul([2 * v for v in qdl[4:8]], quat_conj(qdl[0:4]))[1:4]
    rel = quat_mul(q[0:4], quat_conj(qdl[0:4]))
    # Its rows are in the units of the PDQ rows (half the rotation vector, then half the position error
    # in mm), so that one tolerance means the same for both.
    pose = ca.vertcat(*[rel[k] for k in (1, 2, 3)], *[0.5 * (pos[k] - pos_d[k]) for k in range(3)])
    qv = ca.vertcat(*q)
    # Rows in mm: a rotation error of the real part turns a robot of length L by about twice that
    # angle, which moves the tip by about L times the row, so the real-part rows are scaled by L.
    scale = ca.DM([robot.total_length_mm] * 3 + [1.0] * 3)
    sub = ca.DM([robot.total_length_mm] * 4 + [1.0] * 4) * sub
    div = scale * div
    pose = scale * pose
    out = []
    for name, c in (("pdq_eval_sub", sub), ("pdq_eval_div", div), ("pdq_eval_pose", pose)):
        jac = ca.densify(ca.jacobian(c, x))
        out.append(ca.Function(name, [x, qd], [qv, c, jac]))
    return [*out, htm_function(robot)]


def config_header(robot: RobotModel, eval_work: int) -> str:
    """The generated pdq_config.h: the robot's size, length and limits, the model's work space and
    the buffer layout (layout.c_defines)."""
    limits = ", ".join(repr(float(v)) for v in robot.max_bending_rad())
    return (
        "/* Generated by pdqik.server.core.codegen for one robot: do not edit. */\n"
        "#ifndef PDQ_CONFIG_H\n#define PDQ_CONFIG_H\n"
        f"#define NSEC {robot.n_sections}\n"
        f"#define THETA_MAX_INIT {{{limits}}}\n"
        f"#define TOTAL_LENGTH_MM {float(robot.total_length_mm)!r}\n"
        + _tendon_defines(robot)
        + f"#define EVAL_SZ_W {eval_work}\n"
        + c_defines()
        + "#endif\n"
    )


def _tendon_defines(robot: RobotModel) -> str:
    """The tendon layout as C initialisers: cables per section, their radius and direction."""
    angles = [a for sec in robot.sections for a in sec.tendons.cable_angles_rad()]

    def init(values: list) -> str:
        return "{" + ", ".join(repr(v) for v in values) + "}"

    return (
        f"#define CABLES {len(angles)}\n"
        f"#define TENDON_COUNT_INIT {init([sec.tendons.count for sec in robot.sections])}\n"
        f"#define TENDON_RADIUS_INIT {init([float(sec.tendons.radius_mm) for sec in robot.sections])}\n"
        f"#define CABLE_COS_INIT {init([math.cos(a) for a in angles])}\n"
        f"#define CABLE_SIN_INIT {init([math.sin(a) for a in angles])}\n"
    )


def generate_sources(robot: RobotModel) -> dict[str, str]:
    """Every file of the solver library by name: pdq_config.h, the generated pdq_model.c and the
    driver (DRIVER_FILES)."""
    import casadi as ca

    funcs = _functions(robot)
    cg = ca.CodeGenerator(
        "pdq_model.c", {"with_header": False, "casadi_real": "double", "casadi_int": "long long int"}
    )
    for f in funcs:
        cg.add(f)
    if any(int(f.sz_iw()) for f in funcs):
        raise SolverBuildError(
            "generated model needs integer work space; the driver does not provide it (update csrc/pdq_sqp.c)"
        )
    config = config_header(robot, max(int(f.sz_w()) for f in funcs))
    return {"pdq_config.h": config, "pdq_model.c": cg.dump(), **driver_sources()}


def build_library(robot: RobotModel, force: bool = False) -> BuildInfo:
    """Returns the compiled solver for this robot, compiling it only when not cached.

    Raises:
        SolverBuildError: no compiler, or compilation failed (its output is in the message).
    """
    cc = c_compiler()
    key = build_key(robot, cc)
    return compile_cached(
        f"pdq_{robot.n_sections}s_{key}.so",
        key,
        lambda: generate_sources(robot),
        cc=cc,
        flags=SOLVER_CFLAGS,
        force=force,
    )


def compile_cached(
    name: str,
    key: str,
    sources: Callable[[], dict[str, str]],
    *,
    cc: str | None = None,
    flags: tuple[str, ...] = CFLAGS,
    force: bool = False,
) -> BuildInfo:
    """Compiles the C files ``sources()`` into ``cache_dir()/name`` unless that file exists.

    Args:
        name: File name of the library; it must contain ``key``.
        key: The cache key the name was made from.
        sources: Called (only when compiling) for every file by name; the ``.c`` files are the
            translation units, compiled and linked in one command (headers are found beside them).
        cc: The compiler (default: c_compiler()).
        flags: Compiler flags.
        force: Compile even when cached.

    Raises:
        SolverBuildError: no compiler, an unwritable cache, or compilation failed.
    """
    import time

    cc = cc or c_compiler()
    folder = cache_dir()
    lib = folder / name
    if lib.exists() and not force:
        return BuildInfo(lib, key, compiled=False, compile_seconds=0.0)
    start = time.perf_counter()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SolverBuildError(
            f"cannot create the solver cache folder {str(folder)!r}: {exc.strerror}; "
            f"set {CACHE_ENV} to a writable folder"
        ) from exc
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        units = []
        for file_name, text in sources().items():
            path = Path(tmp) / file_name
            path.write_text(text, encoding="utf-8")
            if file_name.endswith(".c"):
                units.append(str(path))
        tmp_lib = Path(tmp) / lib.name
        cmd = [cc, *flags, "-I", tmp, "-o", str(tmp_lib), *units, "-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise SolverBuildError(
                f"cannot run the C compiler {cc!r}: {exc.strerror}; install gcc or "
                f"set {CC_ENV} to a working compiler"
            ) from exc
        if proc.returncode != 0:
            raise SolverBuildError(f"compiling {name} failed ({' '.join(cmd)}):\n{proc.stderr[-4000:]}")
        os.replace(tmp_lib, lib)  # atomic: a concurrent start sees the old file or the new one
    return BuildInfo(lib, key, compiled=True, compile_seconds=time.perf_counter() - start)
