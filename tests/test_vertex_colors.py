"""Per-vertex colours (Mesh.colors): they multiply the material's colour in every shading mode
(interpolated for Gouraud, Phong and PBR, the face's mean for flat shading), displaced meshes
interpolate them onto their generated vertices, meshes without them are unchanged, and bad
colours are refused."""

from __future__ import annotations

import warnings

import analytic as an
import numpy as np
import pytest
from test_pbr import FRONT, brdf

import wgraster as wr
from wgraster.encode import tessellated_colors
from wgraster.tessellation import pattern, tessellate
from wgraster.texture import SRGB8_TABLE

LIGHTS = [wr.DirectionalLight((0, 0, -1), intensity=1.5), wr.AmbientLight(intensity=0.2)]
BASE = np.array([0.9, 0.8, 0.7])


def affine_color(p: np.ndarray) -> np.ndarray:
    """A colour affine in (x, y) over [-1, 1]^2, so that interpolating it over any
    triangulation gives it back exactly."""
    x, y = p[..., 0] + 1, p[..., 1] + 1
    return np.stack([0.2 + 0.3 * x, 0.3 + 0.25 * y, 0.9 - 0.2 * x], axis=-1)


def grid(n: int = 4, colors: bool = True, uvs: bool = False) -> wr.Mesh:
    """n x n quads over [-1, 1]^2 of z = 0, facing +z, coloured by affine_color."""
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t)
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    k = np.arange(n * (n + 1)).reshape(n, n + 1)[:, :n].ravel()
    faces = np.concatenate([np.stack([k, k + 1, k + n + 2], 1), np.stack([k, k + n + 2, k + n + 1], 1)])
    return wr.Mesh.from_arrays(v, faces, normals=np.tile([0.0, 0.0, 1.0], (len(v), 1)),
                               uvs=(v[:, :2] + 1) / 2 if uvs else None,
                               colors=affine_color(v) if colors else None)


def pixel_points(cam: wr.Camera) -> np.ndarray:
    """World points of the pixel centres on z = 0 (orthographic camera looking down -z)."""
    o, _ = an.pixel_rays(cam)
    return np.concatenate([o[..., :2], np.zeros(o.shape[:-1] + (1,))], axis=-1)


def render(renderer, mesh, material, transform=None, outputs=("color", "color_linear", "triangle_id")):
    scene = wr.Scene()
    scene.add(mesh, material, transform=transform)
    for light in LIGHTS:
        scene.add(light)
    return renderer.render(scene, FRONT, outputs=outputs)


def phong_value(color: np.ndarray, mat: wr.Material) -> np.ndarray:
    """The course's model for N = V = L = +z: K_A I_AL + K_D E + K_S E (V.R = 1)."""
    return mat.ka * color * 0.2 + mat.kd * color * 1.5 + mat.ks * np.asarray(mat.specular) * 1.5


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_interpolated_colors_multiply_the_material_color(renderer, shading):
    """With N, V and L the same everywhere the lighting is linear in the colour, so Phong and
    Gouraud give the affine colour's value at every pixel centre; the specular term is not
    tinted."""
    mat = wr.Material(shading=shading, color=tuple(BASE), ka=0.3, kd=0.6, ks=0.4, shininess=20)
    f = render(renderer, grid(), mat)
    want = phong_value(BASE * affine_color(pixel_points(FRONT)), mat)
    np.testing.assert_allclose(f.color_linear[..., :3], want, rtol=1e-5)
    plain = render(renderer, grid(colors=False), mat)
    assert np.abs(plain.color_linear - f.color_linear).max() > 0.1


def test_pbr_base_color_is_scaled_by_vertex_colors(renderer):
    mat = wr.Material(shading="pbr", color=tuple(BASE), metallic=0.3, roughness=0.6)
    f = render(renderer, grid(), mat)
    base = BASE * affine_color(pixel_points(FRONT))
    z = np.broadcast_to([0.0, 0.0, 1.0], base.shape)
    want = 1.5 * brdf(base, 0.3, 0.6, z, z, z) + 0.2 * base * 0.7
    np.testing.assert_allclose(f.color_linear[..., :3], want, rtol=1e-5)


def test_flat_shading_takes_the_face_mean(renderer):
    """Flat shading lights the centroid: the mean of the face's three vertex colours."""
    mesh = grid()
    mat = wr.Material(shading="flat", color=tuple(BASE), ka=0.3, kd=0.6, ks=0.0)
    f = render(renderer, mesh, mat)
    ids = f.triangle_id
    assert np.all(ids >= 0)
    mean = mesh.colors[mesh.faces][..., :3].astype(np.float64).mean(axis=1)      # (faces, 3)
    want = phong_value(BASE * mean[ids], mat)
    np.testing.assert_allclose(f.color_linear[..., :3], want, rtol=1e-5)
    # one colour per face: constant over each face's pixels
    for t in np.unique(ids)[:5]:
        assert np.ptp(f.color_linear[ids == t][:, :3], axis=0).max() == 0


def test_generated_vertices_get_the_parent_face_colors():
    """The colours of a displaced mesh's generated vertices, in tessellate's order: the parent
    face's three colours interpolated at the grid point's barycentric weights."""
    rng = np.random.default_rng(1)
    colors = rng.uniform(size=(5, 4)).astype(np.float32)
    faces = np.array([[0, 1, 2], [2, 3, 4]])
    level = 3
    got = tessellated_colors(colors, faces, level)
    ij, _ = pattern(level)
    rows, _ = tessellate(faces, level, 0, 0)
    assert got.shape == (len(rows), 4)
    for k, (a, b, c, code) in enumerate(rows):
        i, j = code & 0x3FF, (code >> 10) & 0x3FF
        want = ((level - i - j) * colors[a] + i * colors[b] + j * colors[c]) / level
        np.testing.assert_allclose(got[k], want, rtol=1e-6)


@pytest.mark.slow
def test_displaced_mesh_interpolates_colors_onto_generated_vertices(renderer):
    """Geometric displacement (a zero height map: the plane itself) generates vertices whose
    colours are the parent face's interpolated ones."""
    flat_height = wr.Texture(np.zeros((4, 4), np.float32), srgb=False)
    mat = wr.Material(color=tuple(BASE), ka=0.3, kd=0.6, ks=0.0,
                      displacement=wr.Displacement(flat_height, scale=0.2, tessellation=3))
    f = render(renderer, grid(2, uvs=True), mat)
    want = phong_value(BASE * affine_color(pixel_points(FRONT)), mat)
    np.testing.assert_allclose(f.color_linear[..., :3], want, rtol=1e-5)


def test_white_vertex_colors_and_uncoloured_meshes_keep_their_bytes(renderer):
    """White vertex colours give the bytes of no colours, in every shading mode (a sphere
    each); so do uncoloured meshes in a frame where another mesh has colours."""
    sphere_v, sphere_f = an.icosphere(3)
    modes = ("flat", "gouraud", "phong", "pbr")
    mats = [wr.Material(shading=m, color=(0.7, 0.5, 0.3), ks=0.5, roughness=0.4) for m in modes]
    cam = wr.Camera.look_at((0, 0, 9), (0, 0, 0), width=96, height=48)
    plain = wr.Mesh.from_arrays(sphere_v, sphere_f)
    white = wr.Mesh.from_arrays(sphere_v, sphere_f, colors=np.ones((len(sphere_v), 3)))
    coloured = wr.Mesh.from_arrays(sphere_v, sphere_f, colors=np.full((len(sphere_v), 3), 0.5))
    frames = []
    for meshes in ([plain] * 4, [white] * 4, [plain] * 4 + [coloured]):
        scene = wr.Scene()
        for i, mesh in enumerate(meshes):
            scene.add(mesh, mats[i % 4], transform=wr.translate(-3.3 + 2.2 * (i % 4), 1.3 * (i // 4), 0))
        for light in LIGHTS[:1] + [wr.PointLight((1, 2, 3), intensity=5), LIGHTS[1]]:
            scene.add(light)
        frames.append(renderer.render(scene, cam, outputs=("color", "instance_id")))
    for i in range(4):
        assert (frames[0].instance_id == i).sum() > 100
    assert np.array_equal(frames[0].color, frames[1].color)
    first = frames[2].instance_id < 4
    assert np.array_equal(frames[2].color[first], frames[0].color[first])
    dim = frames[2].instance_id == 4                # the half-grey one: darker than its white twin
    assert dim.sum() > 50
    assert frames[2].color[dim][:, :3].mean() < frames[0].color[frames[0].instance_id == 0][:, :3].mean() - 20


def test_colors_combine_with_the_base_color_texture(renderer):
    tex = wr.Texture(np.full((2, 2, 3), 0.5, np.float32), srgb=False, filter="nearest")
    mat = wr.Material(color=tuple(BASE), ka=0.3, kd=0.6, ks=0.0, texture=tex)
    f = render(renderer, grid(uvs=True), mat)
    want = phong_value(0.5 * BASE * affine_color(pixel_points(FRONT)), mat)
    np.testing.assert_allclose(f.color_linear[..., :3], want, rtol=1e-5)


def test_mesh_stores_linear_rgba():
    v, f = an.icosphere(1)
    m = wr.Mesh.from_arrays(v, f, colors=np.full((len(v), 3), 0.25))
    assert m.colors.dtype == np.float32 and m.colors.shape == (len(v), 4)
    np.testing.assert_array_equal(m.colors[0], [0.25, 0.25, 0.25, 1.0])
    assert wr.Mesh.from_arrays(v, f).colors is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # alpha is kept, and rendered by mask and blend materials
        m = wr.Mesh.from_arrays(v, f, colors=np.full((len(v), 4), 0.5))
    assert m.colors[0, 3] == 0.5


def test_srgb_colors_decode_as_textures_do():
    bytes_ = np.array([[0, 128, 255], [10, 20, 30]], np.uint8)
    lin = wr.srgb_colors(bytes_)
    np.testing.assert_array_equal(lin[:, :3], SRGB8_TABLE[bytes_])
    np.testing.assert_array_equal(lin[:, 3], 1.0)
    rgba = wr.srgb_colors(np.array([[255, 255, 255, 51]], np.uint8))
    assert rgba[0, 3] == pytest.approx(0.2)         # alpha is linear
    fl = wr.srgb_colors(np.array([[0.5, 0.04045, 1.0]]))
    np.testing.assert_allclose(fl[0, :3], [((0.5 + 0.055) / 1.055) ** 2.4, 0.04045 / 12.92, 1.0], rtol=1e-6)
    with pytest.raises(ValueError, match=r"\(N, 3\) or \(N, 4\)"):
        wr.srgb_colors(np.zeros((3, 2), np.uint8))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        wr.srgb_colors(np.full((1, 3), 1.5))


@pytest.mark.parametrize("colors,match", [
    (np.zeros((5, 3)), r"shape \(12, 3\) or \(12, 4\)"),
    (np.zeros((12, 2)), r"shape \(12, 3\) or \(12, 4\)"),
    (np.zeros(12), r"shape"),
    (np.full((12, 3), np.nan), r"in \[0, 1\]"),
    (np.full((12, 3), 1.5), r"vertices \[0, 1, 2, 3, 4\]"),
    (np.zeros((12, 3), np.uint8), "srgb_colors"),
])
def test_bad_colors(colors, match):
    v, f = an.icosphere(0)
    with pytest.raises(ValueError, match=match):
        wr.Mesh.from_arrays(v, f, colors=colors)


def test_colors_edited_in_place_are_checked_at_render(renderer):
    mesh = grid()
    mesh.colors[3, 1] = 2.0
    mesh.touch()
    with pytest.raises(ValueError, match="mesh colors must be in"):
        render(renderer, mesh, wr.Material())
