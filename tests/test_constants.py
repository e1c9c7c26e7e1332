"""Host-side copies of shader constants (plan.py, packing.py) agree with the WGSL sources."""

from __future__ import annotations

import re

import pytest

from wgraster import clusters, packing, plan
from wgraster.shaders import SHADER_DIR


def wgsl_constants() -> dict[str, int]:
    found: dict[str, int] = {}
    for path in sorted(SHADER_DIR.rglob("*.wgsl")):
        for name, value in re.findall(r"^const (\w+): [ui]32 = (\d+)u?;", path.read_text(), re.M):
            assert found.setdefault(name, int(value)) == int(value), f"{name} defined twice differently"
    return found


@pytest.mark.parametrize("name, host", [
    ("DISPATCH_BIN_SCATTER", plan.DISPATCH_BIN_SCATTER), ("DISPATCH_RASTER_TILE", plan.DISPATCH_RASTER_TILE),
    ("DISPATCH_BIN_COUNT", plan.DISPATCH_BIN_COUNT), ("DISPATCH_CLIP", plan.DISPATCH_CLIP),
    ("GRID_PIXELS", plan.GRID_PIXELS), ("GRID_COHERENT", plan.GRID_COHERENT),
    ("SHADE_BLOCK", plan.SHADE_BLOCK), ("TILE", packing.TILE), ("STATUS_WORDS", packing.STATUS_WORDS),
    ("STATUS_RECORDS", packing.STATUS_RECORDS), ("STATUS_CLIP", packing.STATUS_CLIP),
    ("STATUS_NONFINITE", packing.STATUS_NONFINITE), ("CLUSTER", clusters.CLUSTER),
])
def test_host_constant_matches_the_shaders(name, host):
    assert wgsl_constants()[name] == host
