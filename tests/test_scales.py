"""Scale invariance (issue 21): a scene whose lengths are all multiplied by s (positions, the
camera's eye, target, near and far, light positions, bump strength and relief depth) renders
the same image at every scale float32 positions hold. Squared lengths, cross products of edges
and 1 / d^2 grow as s^2 or s^4 and left float32's range near s = 1e±10 (NaN depth, non-unit
normals, black pixels); the shaders now prescale such vectors by a power of two
(wgsl/shared/scaled.wgsl).

Point and spot lights fall off as 1 / d^2, so the same irradiance at scale s needs their
intensity times s^2. Expected at every s against s = 1: the same triangle and instance ids,
depth s times the unscaled (relative error <= 1e-5: float32 rounds the scaled positions
differently), the same unit normals (<= 1e-5) and colours (<= 1 level of 255). At powers of
two, which scale float32 numbers exactly, every output is the same bit for bit.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import trimesh

import wgraster as wr

W, H = 64, 48
OUTPUTS = ("color", "depth", "normal", "triangle_id", "instance_id")
DECADES = [10.0 ** e for e in range(-10, 11, 2) if e]
SPHERE = trimesh.creation.icosphere(subdivisions=2)


def lights(s: float) -> list:
    return [wr.DirectionalLight(direction=(0.4, -0.6, -1.0), intensity=0.7),
            wr.PointLight(position=np.array([-1.0, 2.0, 3.0]) * s, intensity=4.0 * s * s),
            wr.SpotLight(position=np.array([1.0, 3.0, 2.0]) * s, direction=(-0.2, -1.0, -0.5),
                         intensity=6.0 * s * s, inner_angle=20, outer_angle=35),
            wr.AmbientLight(intensity=0.1)]


def spheres(s: float, in_node: bool = False) -> wr.Scene:
    """Flat, Gouraud and Phong spheres side by side, scaled in their vertices or (``in_node``)
    by their nodes' transforms (normals then go through a normal matrix of scale 1 / s)."""
    scene = wr.Scene(background=(0.2, 0.3, 0.4))
    for i, shading in enumerate(("flat", "gouraud", "phong")):
        v = SPHERE.vertices * 0.8 + (1.8 * (i - 1), 0.0, 0.0)
        material = wr.Material(color=(0.8, 0.3 + 0.2 * i, 0.1), ks=0.5, shininess=20, shading=shading)
        if in_node:
            scene.add(wr.Mesh.from_arrays(v, SPHERE.faces), material=material, transform=wr.scale(s))
        else:
            scene.add(wr.Mesh.from_arrays(v * s, SPHERE.faces), material=material)
    for light in lights(s):
        scene.add(light)
    return scene


@cache
def textures() -> tuple[wr.Texture, wr.Texture]:
    """A random height field and a random tangent-space normal map."""
    rng = np.random.default_rng(3)
    height = wr.Texture(rng.random((32, 32, 3)).astype(np.float32), srgb=False, filter="bilinear")
    n = rng.normal(size=(16, 16, 3)) * (0.4, 0.4, 0.0) + (0.0, 0.0, 1.0)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return height, wr.Texture(((n + 1) / 2).astype(np.float32), srgb=False, filter="bilinear")


def detail(s: float) -> wr.Scene:
    """Two quads: a bump and normal mapped one (Phong) and a relief mapped one (flat), whose
    tangent frames grow as s and their products as s^2 to s^4."""
    height, normals = textures()
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    uvs = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], dtype=np.float64)
    scene = wr.Scene(background=(0.2, 0.3, 0.4))
    scene.add(wr.Mesh.from_arrays((quad - (1.05, 0, 0)) * s, [[0, 1, 2], [0, 2, 3]], uvs=uvs),
              material=wr.Material(bump_map=height, bump_strength=0.02 * s, normal_map=normals, ks=0.4,
                                   shading="phong"))
    scene.add(wr.Mesh.from_arrays((quad + (1.05, 0, 0)) * s, [[0, 1, 2], [0, 2, 3]], uvs=uvs),
              material=wr.Material(relief=wr.Relief(map=height, depth=0.05 * s), ks=0.4, shading="flat"))
    for light in lights(s):
        scene.add(light)
    return scene


def perspective(s: float) -> wr.Camera:
    return wr.Camera.look_at(np.array([0.5, 0.6, 5.0]) * s, (0, 0, 0), fov_y=50, width=W, height=H,
                             near=0.1 * s, far=100 * s)


def orthographic(s: float) -> wr.Camera:
    return wr.Camera.orthographic_look_at(np.array([0.5, 0.6, 5.0]) * s, (0, 0, 0), height_extent=4 * s,
                                          width=W, height=H, near=0.1 * s, far=100 * s)


CASES = {
    "spheres": lambda s: (spheres(s), perspective(s)),
    "spheres in scaled nodes, orthographic": lambda s: (spheres(s, in_node=True), orthographic(s)),
    "bump, normal and relief maps": lambda s: (detail(s), perspective(s)),
}
# Relief mapping's binary search turns float32's different rounding of the scaled positions
# into a hit one binary step (depth / 2^8) apart at a pixel or two: normals there differ by
# ~5e-5 (the colours do not).
NORMAL_TOLERANCE = {"bump, normal and relief maps": 1e-4}


REFERENCES: dict[str, wr.Frame] = {}


def render_case(renderer: wr.Renderer, case: str, s: float) -> tuple[wr.Frame, wr.Frame]:
    """The case at scale s and at scale 1 (which shows every object)."""
    if case not in REFERENCES:
        scene, camera = CASES[case](1.0)
        REFERENCES[case] = renderer.render(scene, camera, outputs=OUTPUTS)
        assert set(np.unique(REFERENCES[case].instance_id)) == set(range(-1, len(scene.nodes)))
    return renderer.render(*CASES[case](s), outputs=OUTPUTS), REFERENCES[case]


@pytest.mark.parametrize("s", DECADES)
@pytest.mark.parametrize("case", list(CASES))
def test_same_image_at_every_scale(renderer, case, s):
    got, want = render_case(renderer, case, s)
    assert np.array_equal(got.triangle_id, want.triangle_id)
    assert np.array_equal(got.instance_id, want.instance_id)
    hit = want.triangle_id >= 0
    assert np.all(np.isinf(got.depth[~hit]))
    rel = np.abs(got.depth[hit] / np.float64(s) / want.depth[hit] - 1)
    assert rel.max() <= 1e-5, f"depth relative error {rel.max():.2e}"
    err = np.abs(got.normal - want.normal).max()
    assert err <= NORMAL_TOLERANCE.get(case, 1e-5), f"normal error {err:.2e}"
    assert np.abs(np.linalg.norm(got.normal[hit], axis=-1) - 1).max() <= 1e-5
    diff = np.abs(got.color.astype(int) - want.color.astype(int)).max()
    assert diff <= 1, f"colour differs by {diff} levels"


@pytest.mark.parametrize("s", [2.0 ** -33, 2.0 ** 33])
@pytest.mark.parametrize("case", list(CASES))
def test_power_of_two_scales_are_exact(renderer, case, s):
    """2^±33 (1.2e-10, 8.6e9) scales every float32 position exactly, and prescaling by powers
    of two keeps every product's mantissa: the same bits in every output, depth times s."""
    got, want = render_case(renderer, case, s)
    for name in ("color", "normal", "triangle_id", "instance_id"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name
    assert np.array_equal(got.depth, want.depth * np.float32(s))


def test_positions_beyond_float32_are_refused(renderer):
    """Past float32's range (spheres scaled by 1e39, a camera at 5e38) wgraster refuses the
    scene rather than drawing NaN."""
    with pytest.raises(ValueError, match="overflow float32"):
        spheres(1e39)
    with pytest.raises(ValueError, match="finite"):
        renderer.render(spheres(1.0), perspective(1e38))
