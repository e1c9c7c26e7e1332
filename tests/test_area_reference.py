"""The exact-area-coverage reference (tests/area.py) that anti-aliasing is measured against:
per-pixel areas add up to the polygon's area, known shapes give their analytic fractions,
and the standard sample patterns give the mean errors on random triangles that the
literature quotes (one centre sample about 0.19, Vulkan's 4 samples about 0.07, a 4 x 4
grid about 0.02)."""

from __future__ import annotations

import numpy as np
import pytest
from area import polygon_coverage, sample_coverage

VULKAN_4 = [(0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875)]
GRID_4X4 = [((i + 0.5) / 4, (j + 0.5) / 4) for j in range(4) for i in range(4)]


def test_pixel_areas_add_up_to_the_polygon_area():
    rng = np.random.default_rng(3)
    for _ in range(20):
        tri = rng.uniform(-4, 36, (3, 2))          # partly outside the 32 x 32 image too
        inside = np.clip(tri, 0, 32)
        cov = polygon_coverage(tri, 32, 32)
        assert cov.min() >= 0 and cov.max() <= 1 + 1e-12
        if np.array_equal(inside, tri):
            (ax, ay), (bx, by) = tri[1] - tri[0], tri[2] - tri[0]
            area = 0.5 * abs(ax * by - ay * bx)
            assert cov.sum() == pytest.approx(area, rel=1e-12)


def test_known_shapes():
    rect = np.array([(1.25, 1.5), (3.75, 1.5), (3.75, 2.0), (1.25, 2.0)])
    np.testing.assert_allclose(polygon_coverage(rect, 5, 4)[1], [0, 0.375, 0.5, 0.375, 0])
    half = np.array([(0, 0), (1, 0), (0, 1)])          # the lower-left half of pixel (0, 0)
    assert polygon_coverage(half, 2, 2)[0, 0] == pytest.approx(0.5)
    assert sample_coverage(half, 2, 2, np.array(GRID_4X4))[0, 0] == pytest.approx(10 / 16)


@pytest.mark.parametrize("pattern, expected", [([(0.5, 0.5)], 0.197), (VULKAN_4, 0.071), (GRID_4X4, 0.023)])
def test_sample_patterns_mean_error_on_random_triangles(pattern, expected):
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(30):
        tri = rng.uniform(0, 32, (3, 2))
        exact = polygon_coverage(tri, 32, 32)
        edge = (exact > 0) & (exact < 1)
        errors.append(np.abs(sample_coverage(tri, 32, 32, np.array(pattern)) - exact)[edge])
    assert np.concatenate(errors).mean() == pytest.approx(expected, abs=0.005)
