"""pdq-haptic's command line, without a server: every flag listed, bad values named."""

from __future__ import annotations

import pytest

from pdqik.client.haptic.cli import main

TELEOPERATION_FLAGS = (
    "--device",
    "keyboard",
    "simulated",
    "forcedimension",
    "openhaptics",
    "--wall-stiffness",
    "--limited-damping",
    "--torque-stiffness",
    "--passivity",
    "--max-damping",
    "--stale-ms",
    "--stale-min-ms",
    "--stale-max-ms",
    "--scale",
    "--fit-fraction",
    "--orientation",
    "--frame",
    "--camera-rpy-deg",
    "--force-scale",
    "--clutch-button",
    "--clutch-mode",
    "--homing-timeout-s",
    "--start-mm",
    "--delay-ms",
    "--device-name",
    "--key-step-mm",
)


def test_help_lists_every_teleoperation_flag(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    missing = [flag for flag in TELEOPERATION_FLAGS if flag not in text]
    assert not missing, missing


@pytest.mark.parametrize(
    "args,message",
    [
        (["--stale-ms", "soon"], "--stale-ms 'soon': give 'auto' or a number of ms"),
        (["--stale-ms", "-5"], "stale_ms = -5.0, allowed 0.1 to 10000 ms"),
        (["--wall-stiffness", "-1"], "wall_stiffness_n_per_mm = -1.0, allowed 0 to 100 N/mm"),
        (["--scale", "0"], "position_scale = 0.0, allowed 0.001 to 1000"),
        (["--passivity", "maybe"], "'maybe': give on or off"),
        (["--delay-ms", "-3"], "delay_ms = -3.0, allowed 0 to 10000 ms"),
    ],
)
def test_a_bad_value_is_a_usage_error_that_names_it(capsys, args, message):
    with pytest.raises(SystemExit) as done:
        main(args)
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: pdq-haptic") and message in err
