"""pdq-bench solver: the records it writes (figures are measured, not asserted)."""

from __future__ import annotations

import json
import math

from pdqik.bench.cli import main


def test_solver_benchmark_writes_pdq_and_ij_records_with_the_required_fields(tmp_path, capsys):
    out = tmp_path / "solver.json"
    assert (
        main(
            [
                "solver",
                "--sections",
                "3",
                "--passes",
                "1",
                "--step-mm",
                "0.5",
                "--tolerance-sweep",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    records = json.loads(out.read_text())
    assert {r["algorithm"] for r in records} == {"sqp-dq", "sqp-htm", "pinv-jacobian", "dls-jacobian"}
    for r in records:
        for key in (
            "algorithm",
            "iterations_mean",
            "evaluations_mean",
            "us_per_iteration",
            "sections",
            "p50_us",
            "p99_us",
            "max_us",
            "hz",
            "tip_error_mm_max",
            "orientation_error_rad_max",
        ):
            assert key in r
        assert r["sections"] == 3 and all(math.isfinite(r[k]) for k in ("p50_us", "hz", "tip_error_mm_max"))
        assert r["converged_fraction"] == 1.0
    assert sorted(r["tol_constraint"] for r in records if r["algorithm"] == "sqp-dq") == [
        1e-10,
        1e-8,
        1e-6,
        1e-6,
    ]
    assert all(r["iterations_mean"] >= 1.0 and r["evaluations_mean"] > r["iterations_mean"] for r in records)
    assert "p50 us" in capsys.readouterr().out
