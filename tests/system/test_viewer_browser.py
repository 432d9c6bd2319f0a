"""The served web viewer, opened in headless Chromium: the robot's section colours are on screen.

Chromium is Debian's package; the test installs it with apt-get when it is missing and fails
(never skips) when it cannot. The screenshot is kept as tests/artefacts/viewer_browser.png.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pdqik.proto.status import WireStatus
from pdqik.server.viewer.frame_ring import Frame
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.scene import section_colors
from pdqik.server.viewer.viewer import Viewer

from devtools import ChromiumUnavailable, HeadlessChromium, ensure_chromium
from loopback import free_port

pytestmark = pytest.mark.system

ARTEFACTS = Path(__file__).resolve().parents[1] / "artefacts"
FIRST_LOOK_S = 8.0  # the viewer's wasm needs a few seconds under SwiftShader before it draws
RETRIES, RETRY_S = 3, 3.0
MIN_PIXELS = 40  # per section colour, in the 3D view
TOLERANCE = 40  # per channel: anti-aliasing and blending shift line pixels a little


def _record(viewer: Viewer, frames: int) -> None:
    for i in range(frames):
        a = 2.0 * math.pi * i / frames
        config = [0.9, a, 1.0, a + 2.0, 1.1, a + 4.0]
        viewer.record(
            0,
            Frame(
                i + 1,
                i,
                1_000_000 * i,
                int(WireStatus.OK),
                False,
                40.0,
                90.0,
                0.05,
                0.01,
                config,
                (20.0, 0.0, 130.0, 1.0, 0.0, 0.0, 0.0),
                (20.5, 0.0, 129.5, 1.0, 0.0, 0.0, 0.0),
            ),
        )
        if i % 50 == 49:
            time.sleep(0.02)  # let the logger keep up, as a 1 kHz loop would


def _colour_counts(png: Path, colours: np.ndarray) -> list[int]:
    """Pixels near each colour in the left 55% of the page (the 3D view), below the top bar."""
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    h, w, _ = rgb.shape
    view = rgb[40 : h - 40, : int(0.55 * w)]
    return [int(np.count_nonzero(np.abs(view - c).max(axis=-1) <= TOLERANCE)) for c in colours]


def test_section_colours_appear_in_the_web_viewer(paper_robot):
    try:
        ensure_chromium()
    except ChromiumUnavailable as exc:
        pytest.fail(f"the browser test needs Debian's chromium: {exc}")
    options = ViewerOptions(mode="serve", grpc_port=free_port(), web_port=free_port(), memory_limit="256MB")
    shot = ARTEFACTS / "viewer_browser.png"
    colours = section_colors(paper_robot.n_sections).astype(int)
    # Colours of sections this robot does not have: they must not be found (no false positive).
    absent = section_colors(2 * paper_robot.n_sections)[paper_robot.n_sections :].astype(int)
    with Viewer.start([paper_robot], options) as viewer:
        assert viewer.endpoints["web_url"].startswith("http://127.0.0.1:")
        _record(viewer, 300)
        with HeadlessChromium(viewer.endpoints["web_url"] + "&renderer=webgl") as browser:
            time.sleep(FIRST_LOOK_S)
            for attempt in range(RETRIES + 1):
                browser.screenshot(shot)
                counts = _colour_counts(shot, colours)
                if min(counts) >= MIN_PIXELS or attempt == RETRIES:
                    break
                time.sleep(RETRY_S)
        stats = viewer.close()
    assert stats["frames_recorded"] == 300 and stats["frames_dropped"] == 0
    assert min(counts) >= MIN_PIXELS, (
        f"section colours {colours.tolist()} found on {counts} pixels of the 3D view, want "
        f">= {MIN_PIXELS} each; see {shot}"
    )
    absent_counts = _colour_counts(shot, absent)
    assert max(absent_counts) < MIN_PIXELS, (
        f"colours {absent.tolist()} of sections the robot lacks cover {absent_counts} pixels; "
        f"the colour check cannot tell sections apart; see {shot}"
    )
