"""A mesh drawn by several nodes is uploaded once: its model-space vertices, uvs and colours
are one copy in the GPU buffers, each node gets its own world-space vertices, and the image
is the one of separate copies of the mesh, byte for byte."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import trimesh

import wgraster as wr

OUTPUTS = ("color", "color_linear", "depth", "normal", "triangle_id", "instance_id")


def _mesh() -> wr.Mesh:
    tm = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
    uv = np.c_[0.5 + 0.5 * tm.vertices[:, 0], 0.5 + 0.5 * tm.vertices[:, 1]]
    colors = np.c_[0.5 + 0.5 * tm.vertices, np.ones(len(tm.vertices))]
    return wr.Mesh.from_arrays(tm.vertices, tm.faces, uvs=uv, colors=colors)


def _checker() -> wr.Texture:
    return wr.Texture((((np.indices((16, 16)) // 4).sum(0) % 2) * 255).astype(np.uint8)[..., None].repeat(3, -1))


def _scene(shared: bool, materials: list[wr.Material], displaced: bool) -> wr.Scene:
    """One node per material, all of one mesh (or of copies of it), and a displaced node of
    another mesh below them when ``displaced``."""
    mesh = _mesh()
    scene = wr.Scene(background=(0.1, 0.1, 0.1))
    for k, mat in enumerate(materials):
        scene.add(mesh if shared else copy.deepcopy(mesh), material=mat, transform=wr.translate(-1 + k, 0.3, 0))
    if displaced:
        height = wr.Texture(np.full((8, 8), 0.5, np.float32), srgb=False)
        plane = wr.Mesh.from_arrays([(-2, -1, 0), (2, -1, 0), (2, -0.4, 0), (-2, -0.4, 0)], [(0, 1, 2), (0, 2, 3)],
                                    uvs=[(0, 0), (1, 0), (1, 1), (0, 1)])
        scene.add(plane, material=wr.Material(displacement=wr.Displacement(height, scale=0.2, tessellation=4)))
    scene.add(wr.DirectionalLight((0.3, -0.4, -1.0)))
    scene.add(wr.AmbientLight(intensity=0.2))
    return scene


def _check(materials: list[wr.Material], displaced: bool) -> None:
    cam = wr.Camera.look_at((0, 0, 4), (0, 0, 0), width=96, height=64)
    frames, sizes = {}, {}
    with wr.Renderer() as r:
        for shared in (True, False):
            scene = _scene(shared, materials, displaced)
            frames[shared] = r.render(scene, cam, OUTPUTS)
            sizes[shared] = [len(r.read_buffer(b)) for b in ("positions", "uvs", "colors", "world_pos")]
            r.invalidate()
    mesh_vertices = len(scene.nodes[0].mesh.positions)
    generated = 2 * (4 + 1) * (4 + 2) // 2 if displaced else 0     # the plane's tessellated vertices
    n = len(materials)
    assert sizes[True] == [mesh_vertices + generated] * 3 + [n * mesh_vertices + generated]
    assert sizes[False] == [n * mesh_vertices + generated] * 4
    for name in OUTPUTS:
        np.testing.assert_array_equal(getattr(frames[True], name), getattr(frames[False], name), err_msg=name)
    # every node shows, with ids of its own mesh's faces
    assert set(np.unique(frames[True].instance_id)) == set(range(-1, n + displaced))
    assert frames[True].triangle_id.max() < len(scene.nodes[0].mesh.faces)


def test_a_shared_mesh_is_uploaded_once_and_renders_as_copies_would():
    _check([wr.Material(texture=_checker()), wr.Material(color=(0.2, 0.5, 0.9))], displaced=False)


@pytest.mark.slow
def test_shared_meshes_with_every_shading_mode_and_displacement():
    _check([wr.Material(texture=_checker()), wr.Material(shading="gouraud"),
            wr.Material(shading="pbr", roughness=0.4)], displaced=True)
