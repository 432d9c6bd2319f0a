"""The viewer tests' shared fixture: a small frame ring (test_frame_ring, test_frame_writer)."""

from __future__ import annotations

import pytest

from pdqik.server.viewer.frame_ring import FrameLayout, FrameRing


@pytest.fixture
def ring():
    r = FrameRing.create(FrameLayout(capacity=8, max_sections=3, max_cables=6))
    yield r
    r.close()
