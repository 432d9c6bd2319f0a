"""pdq-bench capacity's verdicts and its command line (the runs themselves: tests/system)."""

from __future__ import annotations

import pytest

from pdqik.bench.capacity import judge
from pdqik.bench.cli import build_parsers, main


def _args(*flags: str):
    parser, _ = build_parsers(["capacity"])
    return parser.parse_args(["capacity", *flags])


def _step(sent=10_000, *, missed=0, lost=0, superseded=0, skipped=0, closes=True, agrees=True) -> dict:
    answered = sent - lost - superseded
    return {
        "targets": {
            "sent": sent,
            "answered": answered,
            "superseded": superseded,
            "rejected": 0,
            "lost": lost,
            "missed": missed,
            "expired": 0,
            "skipped": skipped,
        },
        "closes": closes,
        "server_agreement": {"lt0": {"agrees": agrees}},
    }


@pytest.mark.parametrize(
    ("step", "holds", "why"),
    [
        (_step(), True, ""),
        (_step(missed=10), True, ""),  # 0.1 %: still within
        (_step(missed=11), False, "misses 0.11 % > 0.1 %"),
        (_step(missed=6, lost=6), False, "misses 0.12 %"),  # a lost Target is a miss
        (_step(superseded=100), True, ""),
        (_step(superseded=101), False, "superseded 1.01 % > 1 %"),
        (_step(skipped=20), False, "the generator fell behind (skipped 0.20 % of its slots)"),
        (_step(closes=False), False, "the accounting does not close"),
        (_step(agrees=False), False, "the server's counters disagree"),
    ],
)
def test_a_step_holds_only_within_both_limits_at_the_generators_pace_and_with_the_books_closed(
    step, holds, why
):
    judge(step, _args())
    assert step["holds"] is holds
    assert why in "; ".join(step["why_not"])
    assert step["consistent"] is (step["closes"] and step["server_agreement"]["lt0"]["agrees"])


def test_the_thresholds_are_flags():
    step = _step(missed=50)
    judge(step, _args("--miss-threshold", "0.01"))
    assert step["holds"]


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--robots", "4,2"], "argument --robots: '4,2': rising counts in 1..64"),
        (["--robots", "1,x"], "argument --robots: '1,x' is not a list of counts"),
        (["--seconds", "0"], "--seconds 0 is outside"),
        (["--rate", "50000"], "--rate 50000 is outside"),
        (["--workers", "none"], "--workers 'none': pass robots, auto or a count"),
        (["--phases", "0"], "--phases 0"),
        (["--layout", "cluster"], "--layout: invalid choice"),
        (["--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_flags_are_usage_errors_that_name_the_flag(flags, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(["capacity", *flags])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: pdq-bench capacity") and message in err, err
