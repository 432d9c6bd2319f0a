"""The compiled-code cache: built once, reused, rebuilt when the geometry changes."""

from __future__ import annotations

import subprocess

import pytest

from pdqik.server.core import codegen, layout
from pdqik.server.core.errors import SolverBuildError
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.solver import IkSolver, SolveStatus


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(codegen.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_first_start_compiles_and_a_second_start_does_not(fresh_cache):
    robot = uniform_robot(2, length_mm=40.0)
    first = codegen.build_library(robot)
    second = codegen.build_library(robot)
    assert first.compiled and not second.compiled
    assert first.library_path == second.library_path
    assert first.library_path.parent == fresh_cache
    assert second.compile_seconds == 0.0


def test_a_changed_geometry_compiles_a_new_library(fresh_cache):
    a = codegen.build_library(uniform_robot(2, length_mm=40.0))
    b = codegen.build_library(uniform_robot(2, length_mm=41.0))
    c = codegen.build_library(uniform_robot(2, length_mm=40.0, max_bending_deg=90.0))
    assert b.compiled and c.compiled
    assert len({a.key, b.key, c.key}) == 3
    assert len(list(fresh_cache.glob("*.so"))) == 3


def test_a_solver_from_the_cache_solves_like_a_fresh_one(fresh_cache):
    robot = uniform_robot(2, length_mm=40.0)
    fresh = IkSolver(robot)
    cached = IkSolver(robot)
    assert fresh.build_info.compiled and not cached.build_info.compiled
    target = [10.0, 0.0, 70.0, 1.0, 0.0, 0.0, 0.0]
    a, b = fresh.solve(target), cached.solve(target)
    assert a.values == b.values
    assert a.status in tuple(SolveStatus)


def test_the_key_covers_the_casadi_version_the_model_code_and_the_driver(monkeypatch):
    import casadi

    robot = uniform_robot(3)
    key = codegen.build_key(robot, "cc")
    monkeypatch.setattr(casadi, "__version__", "0.0.0")
    assert codegen.build_key(robot, "cc") != key
    monkeypatch.undo()
    real_model, real_driver = codegen._model_source, codegen._driver_source
    monkeypatch.setattr(codegen, "_model_source", lambda: real_model() + "# edited")
    assert codegen.build_key(robot, "cc") != key
    monkeypatch.setattr(codegen, "_model_source", real_model)
    monkeypatch.setattr(codegen, "_driver_source", lambda: real_driver() + "/* edited */")
    assert codegen.build_key(robot, "cc") != key


def test_generated_config_bakes_in_the_bending_limits_and_the_layout():
    src = codegen.generate_sources(uniform_robot(2, max_bending_deg=90.0))
    config = src["pdq_config.h"]
    assert "#define NSEC 2" in config
    assert "#define THETA_MAX_INIT {1.5707963267948966, 1.5707963267948966}" in config
    assert f"#define PDQ_OUT_EXTRA {layout.OUTPUT_EXTRA}" in config
    assert set(src) == {"pdq_config.h", "pdq_model.c", *codegen.DRIVER_FILES}


@pytest.mark.parametrize("name", [n for n in codegen.DRIVER_FILES if n.endswith(".c")])
def test_every_driver_file_compiles_on_its_own_without_warnings(name, tmp_path):
    sources = codegen.generate_sources(uniform_robot(3))
    for file_name, text in sources.items():
        (tmp_path / file_name).write_text(text, encoding="utf-8")
    cmd = [
        codegen.c_compiler(),
        "-std=gnu11",
        "-fsyntax-only",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-I",
        str(tmp_path),
        str(tmp_path / name),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr


def test_a_missing_compiler_is_a_named_error(fresh_cache, monkeypatch):
    monkeypatch.setenv(codegen.CC_ENV, "/nonexistent/cc")
    with pytest.raises(SolverBuildError, match=r"cannot run the C compiler '/nonexistent/cc'"):
        codegen.build_library(uniform_robot(2, length_mm=33.0))


def test_an_unwritable_cache_is_a_named_error(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(codegen.CACHE_ENV, str(blocker / "cache"))
    with pytest.raises(SolverBuildError, match=r"cannot create the solver cache folder"):
        codegen.build_library(uniform_robot(2, length_mm=34.0))
