"""A client written from the contract alone: code generated from proto/pdqik.proto with
grpc_tools.protoc into a temporary folder, eclipse-zenoh, and docs/examples/outside_client.py run
as it is, in an isolated interpreter that cannot import pdqik, against a real pdq-server."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from server_process import ANSWERS_NOT_TIMING, ServerProcess

pytestmark = pytest.mark.system

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "docs" / "examples" / "outside_client.py"
#: Runs the example with every import of pdqik refused, then says whether any pdqik module got in.
ISOLATED = """
import runpy, sys
class RefusePdqik:
    def find_spec(self, name, path=None, target=None):
        if name == "pdqik" or name.startswith("pdqik."):
            raise ImportError(f"the outside client imported {name}")
        return None
sys.meta_path.insert(0, RefusePdqik())
sys.argv = sys.argv[1:]
try:
    runpy.run_path(sys.argv[0], run_name="__main__")
    code = 0
except SystemExit as exc:
    code = exc.code
leaked = sorted(m for m in sys.modules if m == "pdqik" or m.startswith("pdqik."))
print("pdqik modules:", leaked, file=sys.stderr)
sys.exit(3 if leaked else code)
"""


def _generate(out: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "grpc_tools.protoc",
            f"-I{REPO / 'proto'}",
            f"--python_out={out}",
            "pdqik.proto",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert (out / "pdqik_pb2.py").is_file()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("outside")
    gen = tmp / "gen"
    gen.mkdir()
    _generate(gen)
    # the answers are checked here, not their timing: none is late or expired on a loaded machine
    with ServerProcess(tmp, ["paper3.toml"], *ANSWERS_NOT_TIMING) as server:
        done = subprocess.run(
            [
                sys.executable,
                "-I",
                "-c",
                ISOLATED,
                str(EXAMPLE),
                "--generated",
                str(gen),
                "--connect",
                server.endpoint,
                # a few targets in flight: no queue on the way can overflow, on any machine
                "--window",
                "4",
            ],
            capture_output=True,
            text=True,
            timeout=180,
            cwd=tmp,
            check=False,
        )
        log = server.log()
    assert "pdqik modules: []" in done.stderr, done.stderr
    assert done.returncode in (0, 1), done.stderr + log
    result = json.loads(done.stdout)
    result["exit_code"] = done.returncode
    return result


def test_the_client_asks_for_the_geometry_and_every_answer_it_takes_is_its_own(report):
    assert report["info_ok"]
    # how many are superseded (two targets in one poll) is the machine's timing; none is foreign
    assert report["answered"] > 0 and report["sequences_increase"]
    assert report["superseded_are_own_and_older"]


def test_every_target_is_accounted_for_none_lost_within_a_window_of_four(report):
    assert report["sent"] == report["answered"] + report["superseded"] + report["rejected"] + report["lost"]
    assert report["lost"] == 0 and report["rejected"] == 0


def test_the_answers_agree_with_a_forward_kinematics_and_cable_model_written_from_the_contract(report):
    assert report["tip_error_mm_max"] < 1e-6
    assert report["tip_orientation_error_rad_max"] < 1e-9
    assert report["cable_error_mm_max"] < 1e-9
    assert report["ok_tip_to_target_mm_max"] < 1e-3  # an OK answer's tip is at the target


def test_the_arc_is_tracked_ok_within_the_motion_limits(report):
    assert set(report["statuses"]) <= {"STATUS_OK", "STATUS_LIMITED"}, report["statuses"]
    # paced without catch-up bursts, the arc never asks for more than the limits allow
    assert report["statuses"].get("STATUS_OK", 0) > 0.9 * report["answered"], report["statuses"]


def test_errors_and_one_shot_solves_come_as_the_contract_says(report):
    assert report["error_path"] == {"nan": "STATUS_INVALID_TARGET", "repeat": "STATUS_SUPERSEDED"}
    assert report["solves"]["reachable"] == {"reply": "ok", "status": "STATUS_OK"}
    assert report["solves"]["unreachable"] == {"reply": "ok", "status": "STATUS_UNREACHABLE"}  # not reply_err


def test_the_example_judges_itself_passed(report):
    assert report["passed"] and report["exit_code"] == 0
