"""Copying a full run into docs/paper (pdqik.bench.paper.publish)."""

from __future__ import annotations

import json

import pytest

from pdqik.bench.errors import PublishError
from pdqik.bench.paper import publish
from pdqik.bench.paper.report import CSV_NAME, INFO_NAME, JSON_NAME, REPORT_NAME


def run_folder(tmp_path, label="full", git="6dfe9cf", figures=("fig4.png", "fig4.svg"), linked=("fig4",)):
    run = tmp_path / "run"
    (run / "raw").mkdir(parents=True)
    (run / "raw" / "3s_circle_pdq_subtraction.npz").write_bytes(b"raw")
    (run / INFO_NAME).write_text(json.dumps({"config": {"label": label}, "machine": {"git": git}}))
    links = "\n".join(f"![{s}]({s}.png) ([SVG]({s}.svg))" for s in linked)
    (run / REPORT_NAME).write_text(f"# report\n\n{links}\n")
    for name in (JSON_NAME, CSV_NAME, *figures):
        (run / name).write_text(name)
    return run


def test_a_full_run_of_a_committed_tree_is_copied_without_its_raw_data(tmp_path):
    run, dest = run_folder(tmp_path), tmp_path / "docs" / "paper"
    written = publish.publish(run, dest)
    assert sorted(p.name for p in written) == sorted(
        [REPORT_NAME, JSON_NAME, INFO_NAME, CSV_NAME, "fig4.png", "fig4.svg"]
    )
    assert not (dest / "raw").exists() and (dest / "fig4.svg").read_text() == "fig4.svg"


def test_figures_of_an_earlier_publication_that_the_run_does_not_draw_are_removed(tmp_path):
    dest = tmp_path / "docs" / "paper"
    dest.mkdir(parents=True)
    (dest / "old_plot.png").write_text("old")
    (dest / "notes.txt").write_text("kept: not a published file")
    publish.publish(run_folder(tmp_path), dest)
    assert not (dest / "old_plot.png").exists() and (dest / "notes.txt").exists()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"label": "quick"}, "holds a 'quick' run; publish a full run"),
        ({"git": "6dfe9cf-dirty"}, "ran from git '6dfe9cf-dirty': commit the code"),
        ({"figures": ("fig4.png",)}, r"lacks fig4\.svg; was the run finished"),
    ],
)
def test_a_run_that_cannot_be_published_is_refused_with_the_reason(tmp_path, kwargs, match):
    with pytest.raises(PublishError, match=match):
        publish.publish(run_folder(tmp_path, **kwargs), tmp_path / "dest")
    assert not (tmp_path / "dest").exists()


def test_a_folder_without_run_info_is_named_as_not_a_run_folder(tmp_path):
    with pytest.raises(PublishError, match=r"is .* a run folder"):
        publish.check_run(tmp_path)


def test_the_command_line_publishes_a_quick_run_only_when_asked(tmp_path, capsys):
    run = run_folder(tmp_path, label="quick", git="abc-dirty")
    assert publish.main([str(run), str(tmp_path / "a")]) == 1
    assert "publish a full run" in capsys.readouterr().err
    assert publish.main([str(run), str(tmp_path / "b"), "--allow-quick", "--allow-dirty"]) == 0
    assert "6 files" in capsys.readouterr().out
