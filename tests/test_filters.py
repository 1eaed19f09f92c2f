"""pipeline.filters against scipy.ndimage, the filters they stand in for."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import percentile_filter, uniform_filter

from pipeline.filters import box_mean, running_percentile


@pytest.mark.parametrize("shape, size", [((40, 57), 9), ((5, 3), 9), ((1, 1), 3), ((12, 30), 1)])
def test_box_mean_is_scipys_uniform_filter_with_nearest_edges(shape, size):
    x = np.random.default_rng(1).normal(size=shape)
    assert np.allclose(box_mean(x, size), uniform_filter(x, size, mode="nearest"), rtol=0, atol=1e-12)


@pytest.mark.parametrize("n, size", [(500, 241), (100, 241), (7, 3), (1, 5), (60, 1)])
@pytest.mark.parametrize("percent", [0, 10, 50, 99.9, 100])
def test_running_percentile_is_scipys_percentile_filter_with_mirrored_ends(n, size, percent):
    x = np.random.default_rng(n).normal(size=n)
    x[n // 2 : n // 2 + 3] = -5.0  # a glitch of a few samples
    assert np.array_equal(
        running_percentile(x, percent, size), percentile_filter(x, percent, size=size, mode="reflect")
    )


def test_a_long_take_is_sorted_a_chunk_at_a_time():
    x = np.random.default_rng(2).normal(size=10_000)
    assert np.array_equal(running_percentile(x, 10, 241), percentile_filter(x, 10, size=241, mode="reflect"))
