"""Surface detail that has no direction to give (issue 21): a normal-map texel that decodes to
the zero vector (0.5 grey as floats, or bilinear filtering halfway between opposite normals)
leaves the surface normal as it is, as an interpolated vertex normal that cancels out falls
back to the face normal; tangent frames of degenerate or nearly degenerate uv layouts give
finite unit normals.

The scene: a quad filling a 16 x 16 orthographic view head-on, its uvs the identity, so that
every pixel centre maps to uv = (x + 0.5) / 16 exactly, a corner shared by four texels of a
32 x 32 texture: bilinear filtering there is the exact average of those four texels.
"""

from __future__ import annotations

import numpy as np
import pytest

import wgraster as wr

SIZE = 16
QUAD = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
IDENTITY_UV = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
CAMERA = wr.Camera.orthographic_look_at((0, 0, 2), (0, 0, 0), height_extent=2.0, width=SIZE, height=SIZE,
                                        near=0.5, far=4.0)
OUTPUTS = ("color", "color_linear", "depth", "normal", "triangle_id")


def render(renderer: wr.Renderer, material: wr.Material, uvs: np.ndarray = IDENTITY_UV) -> wr.Frame:
    """The quad with ``material`` (and uvs ``uvs``) under a directional and an ambient light."""
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(QUAD, [[0, 1, 2], [0, 2, 3]], uvs=uvs), material=material)
    scene.add(wr.DirectionalLight(direction=(0.3, -0.2, -1.0)))
    scene.add(wr.AmbientLight(intensity=0.1))
    return renderer.render(scene, CAMERA, outputs=OUTPUTS)


def assert_same(got: wr.Frame, want: wr.Frame) -> None:
    """Every output byte for byte (the quad covers the whole image)."""
    assert np.all(want.triangle_id >= 0)
    for name in OUTPUTS:
        assert np.array_equal(getattr(got, name), getattr(want, name)), name


def assert_unit_normals(frame: wr.Frame) -> None:
    n = frame.normal
    assert np.all(np.isfinite(n)) and np.all(np.isfinite(frame.depth)), "NaN normal or depth"
    assert np.abs(np.linalg.norm(n, axis=-1) - 1).max() < 1e-6


def opposite_checker() -> wr.Texture:
    """32 x 32 texels alternating the tangent-space normals +x and -x, bilinear: every 2 x 2
    block averages to the zero vector."""
    img = np.full((32, 32, 3), 0.5, np.float32)
    i, j = np.indices((32, 32))
    img[..., 0] = (i + j) % 2
    return wr.Texture(img, srgb=False, filter="bilinear")


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_grey_normal_map_is_no_normal_map(renderer, shading):
    """rgb = 0.5 decodes to the tangent-space normal (0, 0, 0): the image is that of the same
    material without a normal map, every output byte for byte (it was NaN everywhere)."""
    grey = wr.Texture(np.full((8, 8, 3), 0.5, np.float32), srgb=False)
    want = render(renderer, wr.Material(shading=shading, ks=0.5))
    assert_same(render(renderer, wr.Material(shading=shading, ks=0.5, normal_map=grey)), want)


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_bilinear_average_of_opposite_normals(renderer, shading):
    """Bilinear filtering of a checker of opposite normals at texel corners gives the zero
    vector at every pixel: finite unit normals, and the image without a normal map."""
    frame = render(renderer, wr.Material(shading=shading, ks=0.5, normal_map=opposite_checker()))
    assert_unit_normals(frame)
    assert_same(frame, render(renderer, wr.Material(shading=shading, ks=0.5)))


def height_map() -> wr.Texture:
    return wr.Texture(np.random.default_rng(7).random((16, 16, 3)).astype(np.float32), srgb=False,
                      filter="bilinear")


TILTED = np.float32([0.6, 0.4, 0.9])     # the tangent-space normal (0.2, -0.2, 0.8), unnormalised
DETAIL = {
    "normal map": lambda: {"normal_map": wr.Texture(np.tile(TILTED, (4, 4, 1)), srgb=False)},
    "bump map": lambda: {"bump_map": height_map(), "bump_strength": 0.05},
    "relief": lambda: {"relief": wr.Relief(map=height_map(), depth=0.05)},
}


@pytest.mark.parametrize("detail", list(DETAIL))
@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_equal_uvs_have_no_tangent_frame(renderer, detail, shading):
    """All uvs equal: no tangent frame, so bump, normal and relief maps leave the surface as it
    is (the uv derivatives are zero too: the finest mip level)."""
    equal = np.full((4, 2), 0.3)
    frame = render(renderer, wr.Material(shading=shading, **DETAIL[detail]()), equal)
    assert_unit_normals(frame)
    assert_same(frame, render(renderer, wr.Material(shading=shading), equal))


@pytest.mark.parametrize("detail", list(DETAIL))
@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_nearly_equal_uvs_give_unit_normals(renderer, detail, shading):
    """uvs spanning 3e-10 (a frame whose P_u, P_v are ~1e10 world units per uv unit, their
    cross product ~1e20 and its square past float32): finite unit normals where bump and relief
    mapping gave NaN. The bumps are spread over 1e10 world units, so the normal is the
    surface's; the normal map's tilt does not depend on the frame's size (P_u along +x, P_v
    along +y)."""
    frame = render(renderer, wr.Material(shading=shading, **DETAIL[detail]()), IDENTITY_UV * 3e-10)
    assert_unit_normals(frame)
    m = TILTED * 2.0 - 1.0 if detail == "normal map" else np.array([0.0, 0.0, 1.0])
    assert np.abs(frame.normal - m / np.linalg.norm(m)).max() < 1e-5
