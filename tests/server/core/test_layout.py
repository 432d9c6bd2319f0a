"""The buffer layout has one home (pdqik.server.core.layout): the C code and IkResult follow it."""

from __future__ import annotations

import pytest

from pdqik.server.core import layout
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus
from pdqik.server.runtime.compiled_wire import wire_sources


def test_output_offsets_follow_each_other_without_gaps():
    at = 0
    for name, size in layout.OUTPUT_FIELDS:
        assert layout.OUTPUT_OFFSET[name] == at
        at += size
    assert at == layout.OUTPUT_EXTRA


def test_the_c_defines_name_every_field_and_parameter():
    text = layout.c_defines()
    for name, _ in layout.OUTPUT_FIELDS:
        assert f"#define PDQ_OUT_{name.upper()} {layout.OUTPUT_OFFSET[name]}\n" in text
    for i, name in enumerate(layout.PARAMETERS):
        assert f"#define PDQ_P_{name.upper()} {i}\n" in text


def test_the_compiled_wire_codec_is_built_from_the_same_defines():
    assert wire_sources()["pdq_layout.h"] == layout.c_defines()


@pytest.mark.parametrize("sections", [1, 3, 5])
def test_a_compiled_solver_reports_the_layout_python_expects(sections):
    solver = IkSolver(uniform_robot(sections))
    assert solver.compiled_layout() == layout.expected_layout(sections)


def test_the_result_reads_each_field_where_the_solver_wrote_it():
    solver = IkSolver(uniform_robot(3), SolverOptions())
    result = solver.solve([19.8, 0.0, 148.5, 1.0, 0.0, 0.0, 0.0])
    raw = list(solver.raw_output())
    nx = 6
    assert result.status == SolveStatus(int(raw[nx + layout.OUTPUT_OFFSET["status"]]))
    assert result.tip_position_mm == tuple(raw[nx + 8 : nx + 11])
    assert result.iterations == int(raw[nx + layout.OUTPUT_OFFSET["iterations"]])
    assert len(raw) == nx + layout.OUTPUT_EXTRA


def test_the_parameter_vector_has_one_value_per_named_parameter():
    opts = SolverOptions(max_iterations=77, continuation_steps=5)
    params = opts.as_params()
    assert len(params) == len(layout.PARAMETERS)
    assert params[layout.PARAMETERS.index("max_iterations")] == 77.0
    assert params[layout.PARAMETERS.index("continuation_steps")] == 5.0
