"""Regressions found in review: mirrored transforms, huge triangles poking into a corner,
odd disc-light sample grids, binding-size limits, and inputs that must be refused."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import clip_of, ndc_camera, soup_scene
from reference import rasterize

import wgraster as wr


def test_mirrored_transform_keeps_front_faces(renderer):
    """scale(-1, 1, 1) flips the winding: culling and face normals must follow."""
    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3))
    cam = wr.Camera.look_at(eye=(0, 0, 4), width=64, height=64)
    frames = []
    for t in (wr.scale(1), wr.scale(-1, 1, 1)):
        scene = wr.Scene()
        scene.add(sphere, material=wr.Material(shading="flat"), transform=t)
        scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
        frames.append(renderer.render(scene, cam, outputs=("depth", "normal")))
    hit = np.isfinite(frames[0].depth)
    assert np.array_equal(hit, np.isfinite(frames[1].depth))
    np.testing.assert_allclose(frames[1].depth[hit], frames[0].depth[hit], rtol=0.05)   # the near side
    assert (frames[1].normal[hit][:, 2] > 0).all()     # facing the camera


@pytest.mark.parametrize("k", [1185, 2443, 9000])
def test_huge_triangle_poking_into_a_corner(renderer, k):
    """Its clipped pixel bbox is tiny, but its vertices span thousands of pixels: it must not
    take the 32-bit one-thread path."""
    w = h = 64
    s = np.array([[-k, -k], [8, -k], [8, 8]], float)
    x, y = 2 * s[:, 0] / w - 1, 1 - 2 * s[:, 1] / h
    tri = np.stack([x, y, np.full(3, 0.5)], -1)[None]
    got = renderer.render(soup_scene(tri), ndc_camera(w, h), outputs=("triangle_id",)).triangle_id
    want = rasterize(clip_of(tri), w, h).ids
    assert np.array_equal(got, want) and (want == 0).sum() > 30


@pytest.mark.parametrize("samples", [1, 3, 5])
def test_disc_light_with_an_odd_sample_grid(renderer, samples):
    scene = wr.Scene()
    quad = wr.Mesh.from_arrays([[-2, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2]], [[0, 2, 1], [0, 3, 2]])
    scene.add(quad, material=wr.Material(ka=0, kd=1, ks=0))
    scene.add(wr.AreaLight(position=(0, 1, 0), shape="disc", size=0.5, samples=samples))
    cam = wr.Camera.orthographic_look_at(eye=(0, 5, 0), up=(0, 0, -1), height_extent=4, width=32, height=32)
    lin = renderer.render(scene, cam, outputs=("color_linear",)).color_linear
    assert np.all(np.isfinite(lin)) and lin[16, 16, 0] > 0.1


def test_zero_length_normals_are_refused():
    with pytest.raises(ValueError, match="non-zero"):
        wr.Mesh.from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], normals=np.zeros((3, 3)))


def test_shadow_maps_beyond_the_binding_limit_are_a_clear_error(renderer):
    """(Frame-sized buffers past the limit render in bands instead: tests/test_bands.py.)"""
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()))
    scene.add(wr.PointLight(position=(0, 3, 0), shadow=wr.Shadow(resolution=2560)))
    with pytest.raises(ValueError, match="shadow maps"):
        renderer.render(scene, wr.Camera.look_at(eye=(0, 0, 3), width=32, height=32))


def test_textures_on_a_mesh_without_uvs_are_refused(renderer):
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()),
              material=wr.Material(texture=wr.Texture(np.zeros((4, 4, 3), np.uint8))))
    with pytest.raises(ValueError, match="no uvs"):
        renderer.render(scene, wr.Camera.look_at(eye=(0, 0, 3), width=16, height=16))


def test_projective_node_transforms_are_refused(renderer):
    t = np.eye(4)
    t[3, 2] = 0.5
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()), transform=t)
    with pytest.raises(ValueError, match="projective"):
        renderer.render(scene, wr.Camera.look_at(eye=(0, 0, 3), width=16, height=16))


def test_parent_cycles_are_refused():
    a = wr.Node()
    b = wr.Node(parent=a)
    a.parent = b
    with pytest.raises(ValueError, match="cycle"):
        b.world_transform()


def test_non_finite_lights_and_materials_are_refused(renderer):
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()))
    with pytest.raises(ValueError, match="finite"):
        scene.add(wr.AmbientLight(intensity=float("nan")))
    light = scene.add(wr.AmbientLight())
    light.intensity = float("nan")          # a mutation is refused at render
    with pytest.raises(ValueError, match="finite"):
        renderer.render(scene, wr.Camera.look_at(eye=(0, 0, 3), width=16, height=16))
    with pytest.raises(ValueError):
        wr.Material(bump_strength=float("inf"))
    height = wr.Texture(np.ones((4, 4)), srgb=False)
    with pytest.raises(ValueError, match="not both"):
        wr.Material(relief=wr.Relief(height), displacement=wr.Displacement(height))
    with pytest.raises(ValueError, match="relief steps"):
        wr.Relief(height, linear_steps=0)
    with pytest.raises(ValueError, match="relief depth"):
        wr.Relief(height, depth=-0.1)
    with pytest.raises(ValueError, match="tessellation"):
        wr.Displacement(height, tessellation=0)
    with pytest.raises(ValueError, match="displacement scale"):
        wr.Displacement(height, scale=float("nan"))
    with pytest.raises(TypeError, match="wgraster.Relief"):
        wr.Material(relief=height)
    with pytest.raises(TypeError, match="Texture"):
        wr.Displacement(np.ones((4, 4)))


def test_bad_renderer_arguments():
    with pytest.raises(ValueError, match="small_dim"):
        wr.Renderer(small_dim=500)
    with pytest.raises(ValueError, match="chunk_triangles"):
        wr.Renderer(chunk_triangles=0)


@pytest.mark.parametrize("shape", [(3, 5), (1023, 17), (1, 9), (64, 64)])
def test_mip_chain_is_a_box_filter_of_the_whole_image(shape):
    """Every level keeps the image's mean (odd rows and columns are not dropped) and halves
    with floor, as the shader's level sizes assume."""
    img = np.random.default_rng(0).uniform(size=shape + (3,))
    t = wr.Texture(img, srgb=False)
    for k, level in enumerate(t.levels):
        assert level.shape[:2] == (max(1, shape[0] >> k), max(1, shape[1] >> k))
        np.testing.assert_allclose(level[..., :3].mean((0, 1)), img.mean((0, 1)), rtol=1e-5)
    assert t.levels[-1].shape[:2] == (1, 1)
    row = wr.Texture(np.array([[0.0, 0.5, 1.0]]), srgb=False)
    np.testing.assert_allclose(row.levels[1][0, 0, 0], 0.5, rtol=1e-6)


def test_area_light_and_displacement_inputs_are_checked(renderer):
    with pytest.raises(ValueError, match="whole number"):
        wr.AreaLight(samples=2.5)
    with pytest.raises(ValueError, match="diameter"):
        wr.AreaLight(shape="disc", size=(1.0, 2.0))
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()),
              material=wr.Material(displacement=wr.Displacement(wr.Texture(np.ones((4, 4)), srgb=False))))
    with pytest.raises(ValueError, match="uvs"):
        renderer.render(scene, wr.Camera.look_at(eye=(0, 0, 3), width=16, height=16))


def test_every_light_up_to_the_limit_counts_and_one_more_is_refused(renderer):
    """Lights live in a uniform array of MAX_LIGHTS: that many lights of 1/MAX_LIGHTS the
    intensity light the box as one full light does (so none is dropped, each would cost
    1/256 of the radiance), and one more light is a clear error rather than a dropped one."""
    from wgraster.packing import MAX_LIGHTS
    scene = wr.Scene()
    box = scene.add(wr.Mesh.from_trimesh(trimesh.creation.box((2, 2, 0.1))),
                    material=wr.Material(color=(1, 1, 1), ks=0))
    for _ in range(MAX_LIGHTS):
        scene.add(wr.PointLight(position=(0, 0, 2), intensity=1.0 / MAX_LIGHTS))
    cam = wr.Camera.look_at((0, 0, 3), width=24, height=24)
    many = renderer.render(scene, cam, outputs=("color_linear",)).color_linear[8:16, 8:16, :3]
    one = wr.Scene()
    one.add(box.mesh, material=box.material)
    one.add(wr.PointLight(position=(0, 0, 2), intensity=1.0))
    want = renderer.render(one, cam, outputs=("color_linear",)).color_linear[8:16, 8:16, :3]
    assert np.all(want > 0.1)
    np.testing.assert_allclose(many, want, rtol=1e-4)
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    with pytest.raises(ValueError, match=f"at most {MAX_LIGHTS}"):
        renderer.render(scene, cam)
