"""Fig. 3's map: the left panel is the feasible-orientation count, which varies over the plane
(pdqik.bench.paper.plot_density)."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.bench.paper.plot_density import density_figure
from pdqik.bench.paper.plotting import pyplot

pytest.importorskip("matplotlib")


def test_the_left_panel_shows_the_feasible_orientations_and_they_are_not_flat(tiny_run):
    fig = density_figure(tiny_run)
    left, right = [ax for ax in fig.axes if ax.images]  # the colour bars hold no image
    shown = np.asarray(left.images[0].get_array())
    np.testing.assert_array_equal(shown, tiny_run.density.orientations)
    centre = shown.shape[0] // 2
    assert shown[centre, centre] == shown.max() > 0 and np.unique(shown).size >= 2
    assert "orientations" in left.get_title()
    np.testing.assert_array_equal(np.asarray(right.images[0].get_array()), tiny_run.density.configurations)
    pyplot().close(fig)


def test_no_map_no_figure(results):
    assert density_figure(results) is None
