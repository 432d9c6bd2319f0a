"""The paper's values as transcribed (pdqik.bench.paper.reference)."""

from __future__ import annotations

import pytest

from pdqik.bench.paper import reference as ref

METRICS = ("frequency_hz", "tip_error_mm", "pitch_rad", "yaw_rad", "roll_rad", "sbs")


@pytest.mark.parametrize(
    "name, table, misprints",
    [
        ("Table I", ref.TABLE_I, ()),
        # Table II's printed roll mean (8.75e-7) is not the mean of its rows (2.19e-7).
        ("Table II", ref.TABLE_II, ("roll_rad",)),
    ],
)
def test_mean_rows_are_the_mean_of_the_four_paths_as_printed(name, table, misprints):
    for metric in METRICS:
        values = [getattr(table[p], metric) for p in ref.PAPER_PATH_ORDER]
        mean = sum(values) / 4
        printed = getattr(table[ref.MEAN], metric)
        if metric in misprints:
            assert printed != pytest.approx(mean, rel=0.02), f"{name} {metric} is no longer a misprint"
        else:
            assert printed == pytest.approx(mean, rel=0.02), f"{name} {metric}"


def test_table_iv_subtraction_rows_repeat_table_i_except_the_circle_roll_misprint():
    for path, row in ref.TABLE_IV["subtraction"].items():
        for metric in METRICS:
            if (path, metric) == ("circle", "roll_rad"):
                assert row.roll_rad == 4.42e-5 and ref.TABLE_I["circle"].roll_rad == 4.42e-8
            else:
                assert getattr(row, metric) == getattr(ref.TABLE_I[path], metric)


def test_table_iv_frequency_change_follows_from_its_frequencies():
    for path, change in ref.TABLE_IV_FREQUENCY_CHANGE_PERCENT.items():
        sub = ref.TABLE_IV["subtraction"][path].frequency_hz
        div = ref.TABLE_IV["division"][path].frequency_hz
        assert round(100 * (div - sub) / sub) == change


def test_fig4_has_no_invented_bar_values_and_the_paper_ratio_is_about_ten():
    assert ref.FIG4_VALUES_GIVEN is False
    assert pytest.approx(1220 / 123) == ref.PAPER_PDQ_IJ_FREQUENCY_RATIO
    assert ref.table_for("sqp-dq") is ref.TABLE_I and ref.table_for("pinv-jacobian") is ref.TABLE_II
    assert ref.table_for("sqp-dq", "division") is ref.TABLE_IV["division"]
    assert ref.table_for("dls-jacobian") == {} and ref.table_for("sqp-htm") == {}  # the paper ran neither
