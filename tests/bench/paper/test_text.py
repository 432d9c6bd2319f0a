"""The report's prose: provenance, targets and choices (pdqik.bench.paper.text)."""

from __future__ import annotations

import dataclasses

from pdqik.bench.paper import text


def test_the_header_names_the_command_commit_machine_and_load(results):
    lines = "\n".join(text.header_section(dataclasses.replace(results, command="pdq-bench paper --out X")))
    assert "- Command: `pdq-bench paper --out X`" in lines
    assert "`abc0123`" in lines and "test CPU" in lines and "2026-01-01 00:00 UTC" in lines
    assert "load average 1.00 at the start and 1.50 at the end" in lines


def test_a_quick_run_says_it_is_not_the_paper_setting(results):
    assert any("Quick run" in line for line in text.header_section(results))


def test_the_complex_choice_explains_both_aims_and_where_the_literal_one_fails(results):
    changed = dataclasses.replace(
        results,
        summaries=tuple(
            dataclasses.replace(s, first_infeasible_step=84, steps=1375)
            if s.path == "complex_aim_at_L"
            else s
            for s in results.summaries
        ),
    )
    choice = "\n".join(text.choices_section(changed))
    assert "`complex_aim_at_L`" in choice and "from 6 % of the path on (3 sections)" in choice
    assert "pointing away from the base origin (0, 0, 0)" in choice


def test_the_targets_table_carries_the_sbs_targets(tiny_run):
    rows = text.target_rows(tiny_run)
    assert any("SBS²" in r[0] and "floor" in r[0] for r in rows)
    assert any("SBS²" in r[0] and "Table I" in r[0] for r in rows)
