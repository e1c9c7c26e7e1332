"""Pipeline-level guarantees: the adapter is real, near-plane clipping is watertight, both
visibility paths agree byte for byte, renders are deterministic, nothing is dropped when
buffers fill, and resources are reused between frames."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import wgpu
from conftest import clip_of, ndc_camera, soup_scene
from reference import rasterize

import wgraster as wr


def test_a_real_vulkan_adapter_is_used(renderer, renderer32):
    """Fails loudly (instead of skipping) when the Vulkan driver is missing. The device
    reports what it is, and was opened with the features and limits the passes rely on."""
    info = renderer.info
    assert info.name.strip() and info.name != "?"  # e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)' on CI
    assert info.adapter_type in ("CPU", "DiscreteGPU", "IntegratedGPU", "VirtualGPU")
    if info.adapter_type == "CPU":
        assert "llvmpipe" in info.name.lower()  # the CPU adapter is Mesa's lavapipe
    granted = renderer.device.features
    assert "shader-int64" in granted  # integer edge functions
    # 64-bit atomicMax visibility exactly when the adapter offers it (the default), and the
    # device really has the feature the VIS64 shaders need
    assert info.vis64 == ("shader-int64-atomic-min-max" in info.features)
    assert info.vis64 == ("shader-int64-atomic-min-max" in granted)
    assert info.visibility_path.startswith("64-bit" if info.vis64 else "two-phase")
    assert info.timestamps == ("timestamp-query" in info.features) == ("timestamp-query" in granted)
    # the renderer sizes its buffers by the adapter's whole storage-binding limit
    binding = renderer.device.limits["max-storage-buffer-binding-size"]
    assert binding == renderer.device.adapter.limits["max-storage-buffer-binding-size"] == renderer.pool.max_binding
    # the forced 32-bit path opens its device without 64-bit atomics
    assert not renderer32.info.vis64 and "shader-int64-atomic-min-max" not in renderer32.device.features
    assert renderer32.info.visibility_path.startswith("two-phase")


def grid_mesh(n: int, size: float, y: float) -> wr.Mesh:
    u = np.linspace(-size, size, n + 1)
    gx, gz = np.meshgrid(u, u)
    pos = np.stack([gx.ravel(), np.full(gx.size, y), gz.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3), np.stack([a, c, b], -1).reshape(-1, 3)])
    return wr.Mesh.from_arrays(pos, faces)


def test_near_plane_clipping_is_watertight(renderer):
    """A floor that runs from behind the camera to far ahead: the near plane cuts through
    many triangles. The covered region must have no holes between the near-plane line and
    the horizon, the two interleaved halves of the mesh must never overlap, and coverage must
    agree with the reference except along the near-plane cut (float64 clip there)."""
    mesh = grid_mesh(40, 20.0, -0.25)
    cam = wr.Camera.look_at(eye=(0, 0, 0), target=(0, 0, -1), fov_y=60, width=192, height=144,
                            near=0.5, far=40)
    scene = wr.Scene()
    scene.add(mesh, material=wr.Material(double_sided=True))
    full = renderer.render(scene, cam, outputs=("triangle_id", "depth"))
    hit = full.triangle_id >= 0
    # near-plane cut at z = -0.5: y_ndc = f * y / 0.5; horizon at the image centre row
    f = 1 / np.tan(np.radians(30))
    cut_row = (1 - f * -0.25 / 0.5) / 2 * 144
    horizon_row = 72
    rows = np.arange(144) + 0.5
    band = (rows > horizon_row + 3) & (rows < cut_row - 1.5)
    assert band.sum() > 20
    assert hit[band].all(), "holes in the clipped floor"
    assert not hit[rows > cut_row + 1.5].any(), "geometry in front of the near plane drawn"
    assert np.nanmin(full.depth[hit]) >= 0.5 - 1e-4
    masks = []
    for part in (0, 1):
        s = wr.Scene()
        faces = mesh.faces[part::2]
        s.add(wr.Mesh.from_arrays(mesh.positions, faces), material=wr.Material(double_sided=True))
        masks.append(renderer.render(s, cam, outputs=("triangle_id",)).triangle_id >= 0)
    assert not np.any(masks[0] & masks[1]), "a pixel covered twice across a clipped edge"
    assert np.array_equal(masks[0] | masks[1], hit)
    p = np.c_[mesh.positions, np.ones(len(mesh.positions))] @ (cam.projection_matrix @ cam.view_matrix).T
    ref = rasterize(p[mesh.faces.astype(np.int64)].astype(np.float32), 192, 144)
    differ = (ref.ids >= 0) != hit
    assert differ.sum() <= 2 * 192, f"{differ.sum()} pixels disagree with the reference"


def test_triangles_beyond_the_guard_band(renderer):
    """Vertices thousands of screens away are clipped to the guard band, not overflowed."""
    tri = np.array([[[-3000.0, -3000.0, 0.5], [3000.0, -3000.0, 0.5], [0.0, 3000.0, 0.5]]])
    frame = renderer.render(soup_scene(tri), ndc_camera(64, 64), outputs=("triangle_id",))
    assert (frame.triangle_id == 0).all()


def demo_like_scene() -> tuple[wr.Scene, wr.Camera]:
    scene = wr.Scene(background=(0.1, 0.1, 0.12, 1.0))
    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3))
    for i, shading in enumerate(("flat", "gouraud", "phong")):
        scene.add(sphere, material=wr.Material(color=(0.8, 0.3, 0.2), shading=shading),
                  transform=wr.translate(2.2 * (i - 1), 0, 0))
    scene.add(grid_mesh(8, 5, -1.0), material=wr.Material(color=(0.6, 0.6, 0.6), ks=0.0))
    scene.add(wr.DirectionalLight(direction=(-1, -2, -1)))
    scene.add(wr.PointLight(position=(0, 3, 2), intensity=6))
    scene.add(wr.SpotLight(position=(2, 4, 0), direction=(0, -1, 0), intensity=10))
    scene.add(wr.AmbientLight(intensity=0.3))
    cam = wr.Camera.look_at(eye=(0, 2, 7), target=(0, 0, 0), width=160, height=120)
    return scene, cam


ALL = wr.OUTPUTS


def test_both_visibility_paths_are_byte_identical(renderer, renderer32):
    assert renderer32.info.vis64 is False
    scene, cam = demo_like_scene()
    a = renderer.render(scene, cam, outputs=ALL)
    b = renderer32.render(scene, cam, outputs=ALL)
    for name in ALL:
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    rng = np.random.default_rng(0)
    tris = rng.uniform(-1.2, 1.2, size=(3000, 3, 3))
    tris[..., 2] = np.round(rng.uniform(0.1, 0.9, size=(3000, 1)) * 8) / 8  # many exact ties
    a = renderer.render(soup_scene(tris), ndc_camera(128, 128), outputs=("triangle_id",))
    b = renderer32.render(soup_scene(tris), ndc_camera(128, 128), outputs=("triangle_id",))
    assert np.array_equal(a.triangle_id, b.triangle_id)


@pytest.mark.parametrize("shading,mirrored", [("flat", False), ("gouraud", False), ("phong", False),
                                              ("flat", True), ("phong", True)])
def test_a_single_instance_shades_as_one_of_several(renderer, shading, mirrored):
    """A scene with one mesh node is shaded by a variant that takes instance 0 for every
    pixel (SINGLE_INSTANCE); adding a second node out of view (a different material, so
    the instance index matters) must not change a byte of the first node's pixels.
    Mirrored, the sphere's front faces wind the other way and its face normals (flat
    shading's normals) flip: both renders must take that from the sphere's instance, or
    it shows its inside or is lit from within."""
    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3))
    material = wr.Material(color=(0.8, 0.3, 0.2), shading=shading, ks=0.6)
    transform = wr.rotate_y(20) @ (wr.scale(-1, 1, 1) if mirrored else np.eye(4))
    cam = wr.Camera.look_at(eye=(0, 1, 4), target=(0, 0, 0), width=96, height=80)
    frames = []
    for extra in (False, True):
        scene = wr.Scene()
        if extra:   # behind the camera, first, so the visible sphere is instance 1
            scene.add(sphere, material=wr.Material(color=(0.1, 0.9, 0.1)), transform=wr.translate(0, 0, 9))
        scene.add(sphere, material=material, transform=transform)
        scene.add(wr.DirectionalLight(direction=(-1, -2, -1)))
        scene.add(wr.PointLight(position=(1, 2, 2), intensity=4))
        frames.append(renderer.render(scene, cam, outputs=ALL))
    one, two = frames
    # the outside faces the camera: nearer than the sphere's centre (at distance ~4.12)
    assert np.nanmin(np.where(one.depth < np.inf, one.depth, np.nan)) < 3.3
    assert (one.instance_id >= 0).mean() > 0.15 and set(np.unique(two.instance_id)) == {-1, 1}
    for name in ("color", "color_linear", "depth", "normal", "triangle_id"):
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes(), name


def test_two_renders_are_byte_identical(renderer):
    scene, cam = demo_like_scene()
    a = renderer.render(scene, cam, outputs=ALL)
    b = renderer.render(scene, cam, outputs=ALL)
    for name in ALL:
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_outputs_read_in_place_and_through_staging_are_byte_identical(renderer):
    """On a CPU adapter that has mappable-primary-buffers (lavapipe does) the output buffers
    are mapped and read in place, with no staging copy; a renderer made to read them through
    a staging buffer, as on a GPU, returns the same bytes for every output. (On a GPU both
    renderers read through staging, so this only checks that they agree.)"""
    if renderer.info.adapter_type == "CPU" and wr.device.MAPPABLE in renderer.info.features:
        assert renderer.info.direct_reads
    scene, cam = demo_like_scene()
    # a renderer of its own: the shared one may have read other buffers through staging
    with wr.Renderer() as direct, wr.Renderer() as staged:
        a = direct.render(scene, cam, outputs=ALL)
        staged.pool.direct_reads = False
        b = staged.render(scene, cam, outputs=ALL)
        assert not any(staged.pool[name].usage & wgpu.BufferUsage.MAP_READ for name in staged.pool
                       if name != "staging")
        if direct.info.direct_reads:
            assert direct.pool["out_color"].usage & wgpu.BufferUsage.MAP_READ
            assert "staging" not in direct.pool
    for name in ALL:
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_second_render_compiles_and_uploads_nothing(renderer):
    scene, cam = demo_like_scene()
    renderer.render(scene, cam)
    compiled, uploads = renderer.pipelines.compiled, renderer.uploads
    scene.nodes[0].transform = wr.translate(-2, 0.5, 0)   # a moved node is not a new mesh
    renderer.render(scene, cam)
    assert renderer.pipelines.compiled == compiled
    assert renderer.uploads == uploads


def test_nodes_moved_between_frames_are_drawn_where_they_are(renderer):
    """The renderer re-packs the instances only when a node's transform, material slot or
    place changes: moving a node, then giving it a broken transform, then fixing it, each
    frame must show (or reject) the scene as it is then, as a fresh renderer does."""
    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    scene = wr.Scene()
    left = scene.add(sphere, material=wr.Material(color=(0.9, 0.2, 0.2)), transform=wr.translate(-1.2, 0, 0))
    scene.add(sphere, material=wr.Material(color=(0.2, 0.2, 0.9)), transform=wr.translate(1.2, 0, 0))
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    cam = wr.Camera.look_at(eye=(0, 0, 6), target=(0, 0, 0), width=96, height=64)
    first = renderer.render(scene, cam, outputs=ALL)
    left.transform = wr.translate(-1.2, 0.8, 0)
    moved = renderer.render(scene, cam, outputs=ALL)
    with wr.Renderer() as fresh:
        want = fresh.render(scene, cam, outputs=ALL)
    assert not np.array_equal(first.instance_id, moved.instance_id)
    for name in ALL:
        assert getattr(moved, name).tobytes() == getattr(want, name).tobytes(), name
    left.transform = np.full((4, 4), np.nan)
    with pytest.raises(ValueError, match="non-finite or singular"):
        renderer.render(scene, cam)
    left.transform = wr.translate(-1.2, 0, 0)
    again = renderer.render(scene, cam, outputs=ALL)
    for name in ALL:
        assert getattr(again, name).tobytes() == getattr(first, name).tobytes(), name


def test_frames_that_move_only_the_camera_skip_transform_and_match_a_recomputed_frame(renderer):
    """World-space vertices are recomputed only when the meshes or node transforms change:
    frames from other cameras (perspective, orthographic, one whose near plane cuts the
    floor, with a shadow-casting light) leave transform out and still give exactly what a
    frame that recomputes them gives; moving a node or invalidate() brings it back."""
    sphere = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    scene = wr.Scene()
    ball = scene.add(sphere, material=wr.Material(color=(0.9, 0.3, 0.2)), transform=wr.translate(0, 0.2, 0))
    scene.add(sphere, material=wr.Material(color=(0.2, 0.4, 0.9)), transform=wr.translate(1.5, 0, -1) @ wr.scale(0.6))
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.box((8, 0.1, 8))), transform=wr.translate(0, -1, 0))
    scene.add(wr.DirectionalLight(direction=(-0.3, -1, -0.4), shadow=wr.Shadow(resolution=256)))
    cams = [wr.Camera.look_at((0, 1, 5), width=80, height=60),
            wr.Camera.look_at((3, 0.5, 2), width=80, height=60),
            wr.Camera.orthographic_look_at((0, 4, 3), height_extent=4, width=64, height=64),
            wr.Camera.look_at((0, -0.9, 3), target=(0, -0.9, 0), width=72, height=48, near=0.5)]

    # the reference: a renderer of its own that recomputes the world-space vertices every
    # frame (one per check would spend most of the test opening devices)
    reference = wr.Renderer()

    def check(cam, transformed):
        got = renderer.render(scene, cam, outputs=ALL, profile=True)
        assert ("transform" in got.timings) == transformed
        reference.invalidate()
        want = reference.render(scene, cam, outputs=ALL, profile=True)
        assert "transform" in want.timings
        for name in ALL:
            assert getattr(got, name).tobytes() == getattr(want, name).tobytes(), name
        return got

    with reference:
        renderer.render(scene, cams[0])
        for cam in cams:
            check(cam, transformed=False)
        ball.transform = wr.translate(-1, 0.4, 0.5)
        moved = check(cams[0], transformed=True)
        assert (moved.instance_id == 0).any()
        check(cams[1], transformed=False)
        renderer.invalidate()
        check(cams[1], transformed=True)
        sphere.positions[:] *= 1.2      # edited in place: touch() makes it a new mesh
        sphere.touch()
        check(cams[1], transformed=True)
        check(cams[2], transformed=False)


def test_scene_graph_composes_parent_transforms(renderer):
    scene = wr.Scene()
    commode = scene.group(transform=wr.translate(1, 0, 0) @ wr.rotate_y(90))
    vase = scene.add(wr.Mesh.from_trimesh(trimesh.creation.box()), transform=wr.translate(0, 0, 1),
                     parent=commode)
    np.testing.assert_allclose(vase.world_transform()[:3, 3], (2, 0, 0), atol=1e-12)
    cam = wr.Camera.orthographic_look_at(eye=(0, 5, 0), target=(0, 0, 0), up=(0, 0, -1),
                                         height_extent=6, width=60, height=60)
    f = renderer.render(scene, cam, outputs=("instance_id",))
    ys, xs = np.nonzero(f.instance_id == 1)
    # box of size 1 centred at world x = 2 -> columns (2 +- 0.5 + 3) * 10
    assert xs.min() == 45 and xs.max() == 54 and ys.min() == 25 and ys.max() == 34


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
@pytest.mark.parametrize("lowered", [("record_capacity",), ("list_capacity",), ("record_capacity", "list_capacity")],
                         ids=["records", "tile_list", "both"])
def test_bins_overflowing_tiny_capacities_grow_and_rerun(request, monkeypatch, which, lowered):
    """The fast variant of the next test: a few hundred tile-route triangles piled on one
    corner, with the record and/or tile-list capacities lowered far below what they need.
    The frame must report the overflow, grow what overflowed and re-run, and give exactly
    the pixels of the frame rendered with room to spare (and of the reference)."""
    renderer = request.getfixturevalue(which)
    rng = np.random.default_rng(2)
    n = 600
    base = rng.uniform(0, 8, size=(n, 1, 2))
    s = base + np.array([[0, 0], [20, 1], [3, 22]]) + rng.uniform(0, 1, size=(n, 3, 2))
    x, y = 2 * s[..., 0] / 96 - 1, 1 - 2 * s[..., 1] / 96
    z = np.repeat(rng.permutation(n)[:, None] / (n + 1) * 0.9 + 0.05, 3, axis=1)
    tris = np.stack([x, y, z], -1)
    scene, cam = soup_scene(tris), ndc_camera(96, 96)
    retries = renderer.retries
    want = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    assert renderer.retries == retries                      # the default capacities hold it
    tiny = {"record_capacity": 16, "list_capacity": 64}
    for name in ("record_capacity", "list_capacity", "clip_capacity", "chunk_triangles"):
        monkeypatch.setattr(renderer, name, tiny[name] if name in lowered else getattr(renderer, name))
    got = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    assert renderer.retries > retries
    for name in lowered:
        assert getattr(renderer, name) > tiny[name], name    # grew to what the frame needed
    assert np.array_equal(got, want)
    assert np.array_equal(got, rasterize(clip_of(tris), 96, 96).ids)


@pytest.mark.slow
def test_nothing_is_dropped_when_bins_overflow():
    """Tens of thousands of tile-route triangles piled on one corner overflow the initial
    record and tile-list capacities: the renderer must grow and re-run, not drop."""
    rng = np.random.default_rng(2)
    n = 30000
    base = rng.uniform(0, 8, size=(n, 1, 2))
    s = base + np.array([[0, 0], [20, 1], [3, 22]]) + rng.uniform(0, 1, size=(n, 3, 2))
    x, y = 2 * s[..., 0] / 96 - 1, 1 - 2 * s[..., 1] / 96
    z = np.repeat(rng.permutation(n)[:, None] / (n + 1) * 0.9 + 0.05, 3, axis=1)
    tris = np.stack([x, y, z], -1)
    with wr.Renderer() as r:
        frame = r.render(soup_scene(tris), ndc_camera(96, 96), outputs=("triangle_id",))
        assert r.retries >= 1
    ref = rasterize(clip_of(tris), 96, 96)
    assert np.array_equal(frame.triangle_id, ref.ids)


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
def test_twenty_thousand_tiny_triangles_in_one_corner(request, which):
    """The fast variant of the next test: the same pile (about 35 sub-pixel triangles per
    pixel of a 24 x 24 corner, all on the one-per-thread route, fighting over the same
    visibility-buffer words) at 1/50 of its size, on both visibility paths."""
    renderer = request.getfixturevalue(which)
    rng = np.random.default_rng(4)
    n = 20_000
    base = rng.uniform(0, 24, size=(n, 1, 2))
    s = np.round((base + rng.uniform(0, 1.2, size=(n, 3, 2))) * 1024) / 1024
    x, y = 2 * s[..., 0] / 128 - 1, 1 - 2 * s[..., 1] / 128
    z = np.repeat((rng.permutation(n)[:, None] + 1) / (n + 2), 3, axis=1)
    tris = np.stack([x, y, z], -1)
    frame = renderer.render(soup_scene(tris), ndc_camera(128, 128), outputs=("triangle_id",))
    ref = rasterize(clip_of(tris), 128, 128)
    assert (ref.ids >= 0).sum() > 500
    assert np.array_equal(frame.triangle_id, ref.ids)


@pytest.mark.slow
def test_a_million_tiny_triangles_in_one_corner(renderer):
    rng = np.random.default_rng(4)
    n = 1_000_000
    base = rng.uniform(0, 24, size=(n, 1, 2))
    s = np.round((base + rng.uniform(0, 1.2, size=(n, 3, 2))) * 1024) / 1024
    x, y = 2 * s[..., 0] / 128 - 1, 1 - 2 * s[..., 1] / 128
    z = np.repeat((rng.permutation(n)[:, None] + 1) / (n + 2), 3, axis=1)
    tris = np.stack([x, y, z], -1)
    frame = renderer.render(soup_scene(tris), ndc_camera(128, 128), outputs=("triangle_id",))
    ref = rasterize(clip_of(tris), 128, 128)
    assert np.array_equal(frame.triangle_id, ref.ids)


def test_chunked_setup_matches_single_chunk(renderer):
    """Splitting the triangles into several setup chunks changes nothing."""
    rng = np.random.default_rng(9)
    tris = rng.uniform(-1.1, 1.1, size=(5000, 3, 3))
    tris[..., 2] = np.repeat(rng.permutation(5000)[:, None] / 5001 * 0.9 + 0.05, 3, axis=1)
    scene, cam = soup_scene(tris), ndc_camera(128, 96)
    want = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    with wr.Renderer(chunk_triangles=777) as r:
        got = r.render(scene, cam, outputs=("triangle_id",)).triangle_id
    assert np.array_equal(got, want)


def test_depth_of_a_plane_is_analytic(renderer):
    """A plane facing the camera at distance 3 reads back depth 3 everywhere it covers;
    a nearer quad in front wins."""
    scene = wr.Scene()
    quad = wr.Mesh.from_arrays([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    scene.add(quad, transform=wr.translate(0, 0, -3) @ wr.scale(10))
    scene.add(quad, transform=wr.translate(0.5, 0, -2) @ wr.scale(0.3))
    cam = wr.Camera.look_at(eye=(0, 0, 0), target=(0, 0, -1), fov_y=60, width=128, height=96)
    f = renderer.render(scene, cam, outputs=("depth", "instance_id"))
    far = f.instance_id == 0
    near = f.instance_id == 1
    assert far.mean() > 0.8 and near.sum() > 50
    np.testing.assert_allclose(f.depth[far], 3.0, rtol=2e-6)
    np.testing.assert_allclose(f.depth[near], 2.0, rtol=2e-6)
    # the near quad's pixels are where projection puts it
    xs = np.nonzero(near.any(0))[0]
    fx = 48 / np.tan(np.radians(30))
    assert abs(xs.min() - (64 + fx * 0.2 / 2)) <= 1 and abs(xs.max() + 1 - (64 + fx * 0.8 / 2)) <= 1


@pytest.mark.parametrize("bad", ["nan", "inf"])
def test_non_finite_vertices_are_rejected(bad):
    p = np.array([[0, 0, 0], [1, 0, 0], [0, float(bad), 0]])
    with pytest.raises(ValueError, match="NaN or inf"):
        wr.Mesh.from_arrays(p, [[0, 1, 2]])


def test_bad_indices_and_empty_meshes_are_rejected():
    with pytest.raises(ValueError, match="face indices"):
        wr.Mesh.from_arrays(np.zeros((3, 3)), [[0, 1, 3]])
    with pytest.raises(ValueError, match="face indices"):
        wr.Mesh.from_arrays(np.zeros((3, 3)), [[0, -1, 2]])
    with pytest.raises(ValueError, match="empty"):
        wr.Mesh.from_arrays(np.zeros((0, 3)), np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="shape"):
        wr.Mesh.from_arrays(np.zeros((3, 2)), [[0, 1, 2]])


@pytest.mark.parametrize("size", [(0, 10), (10, -1), (100000, 10), (12.5, 10)])
def test_bad_image_sizes_are_rejected(size):
    with pytest.raises(ValueError, match="image size"):
        wr.Camera.look_at(eye=(0, 0, 3), width=size[0], height=size[1])


def test_missing_file_is_a_clear_error():
    with pytest.raises(FileNotFoundError, match="mesh file not found"):
        wr.Mesh.load("/nonexistent/bunny.obj")


def test_transform_overflow_is_reported_not_drawn(renderer):
    cam = wr.Camera.look_at(eye=(0, 0, 3), width=32, height=32)
    tri = wr.Mesh.from_arrays([[0, 0, 0], [1e10, 0, 0], [0, 1e10, 0]], [[0, 1, 2]])
    scene = wr.Scene()
    scene.add(tri, transform=wr.scale(1e38) @ wr.translate(1e10, 0, 0))
    with pytest.raises(ValueError, match="NaN/inf"):   # caught on the host
        renderer.render(scene, cam)
    scene = wr.Scene()
    scene.add(tri, transform=wr.scale(1e30))   # finite matrices, inf in the transform pass
    with pytest.raises(ValueError, match="NaN/inf"):
        renderer.render(scene, cam)


def test_empty_scene_renders_background(renderer):
    scene = wr.Scene(background=(1.0, 0.5, 0.0, 1.0))
    f = renderer.render(scene, wr.Camera.look_at(eye=(0, 0, 3), width=16, height=8))
    assert (f.color == (255, 128, 0, 255)).all()
    assert np.isinf(f.depth).all() and (f.triangle_id == -1).all() and (f.normal == 0).all()


def shade_lists(renderer) -> tuple[int, int, int, int]:
    """Lengths of the pixel list, the coherent list, the pair list and the few list of the
    last frame's background pass."""
    grid = renderer.read_buffer("shade_grid", np.uint32)
    return int(grid[3]), int(grid[7]), int(grid[11]), int(grid[15])


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
@pytest.mark.parametrize("size", [(37, 29), (64, 8), (48, 24), (3, 5), (40, 13), (42, 1)])
def test_every_pixel_gets_its_outputs_from_background_or_shade(request, which, size):
    """background lists the 4 x 2 pixel blocks holding geometry and writes the background
    outputs of the others; shade writes every pixel of the listed blocks. At widths that are
    a multiple of 4 (block rows read and written with vec4 loads and stores) and at others,
    heights even and odd (a last block row sticking out of the image), with
    blocks that are partly covered, fully covered and empty, every pixel has the right
    outputs: background
    values where empty, and where covered the triangle's id, its depth and, flat shaded at
    constant depth, one colour per triangle."""
    renderer = request.getfixturevalue(which)
    w, h = size
    rng = np.random.default_rng(w)
    tris = np.concatenate([rng.uniform(-1.2, 1.2, (6, 3, 2)), np.repeat(rng.uniform(0.1, 0.9, (6, 1, 1)), 3, 1)], -1)
    scene = soup_scene(tris)
    scene.background = (0.2, 0.4, 0.6, 1.0)
    scene.add(wr.DirectionalLight(direction=(0.3, 0.2, -1)))
    f = renderer.render(scene, ndc_camera(w, h), outputs=wr.OUTPUTS)
    ref = rasterize(clip_of(tris), w, h)
    assert np.array_equal(f.triangle_id, ref.ids)
    bg, hit = ref.ids < 0, ref.ids >= 0
    assert bg.any() and hit.any()
    background = np.round(np.array([0.2, 0.4, 0.6, 1.0]) * 255)
    assert (f.color[bg] == background).all()
    assert np.isinf(f.depth[bg]).all() and (f.normal[bg] == 0).all() and (f.instance_id[bg] == -1).all()
    assert np.allclose(f.color_linear[bg][:, 3], 1.0)
    assert np.allclose(f.depth[hit], -tris[ref.ids[hit], 0, 2], atol=1e-6)
    assert (f.instance_id[hit] == 0).all()
    assert np.allclose(np.linalg.norm(f.normal[hit], axis=-1), 1.0, atol=1e-5)
    for k in np.unique(ref.ids[hit]):
        colours = f.color[ref.ids == k]
        assert (colours == colours[0]).all() and (colours[:, 3] == 255).all()
        assert not (colours[0] == background).all()
    assert sum(shade_lists(renderer)) > 0


def tiny_triangle(x: int, y: int, clockwise: bool = False) -> np.ndarray:
    """A one-pixel triangle (3 x (x, y, z)) around pixel (x, y) of a 64 x 16 NDC-camera
    image at depth 0.1, in front of the big triangles of the block tests."""
    cx, cy = ((x + 0.5) / 64) * 2 - 1, 1 - ((y + 0.5) / 16) * 2
    v = np.array([[cx - 0.02, cy - 0.05, 0.1], [cx + 0.02, cy - 0.05, 0.1], [cx, cy + 0.05, 0.1]])
    return v[[0, 2, 1]] if clockwise else v


# Pixels of the 4 x 2 block at x 12..15, rows 4..5 of the block tests' 64 x 16 image: tiny
# triangles there put the block on the pair list (one), the few list (two or three) and the
# pixel list (four), in front of the big triangle(s) that cover the rest.
TINY_SPOTS = [(13, 5), (14, 4), (12, 4), (15, 5)]


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
def test_a_pixel_shades_the_same_whichever_list_its_block_is_on(request, which):
    """background puts a 4 x 2 block whose covered pixels show one triangle on the coherent
    list, two on the pair list, three or four on the few list (one thread per block, each
    triangle gathered once) and more on the pixel list: tiny triangles in front of pixels of
    one block move it from list to list, and none changes how the block's other pixels, or
    the tiny triangles' pixels, are shaded."""
    big = np.array([[[-3, -3, 0.5], [3, -3, 0.5], [0, 3, 0.2]]])

    renderer = request.getfixturevalue(which)
    lit, lists = [], []
    for n in range(len(TINY_SPOTS) + 1):
        tris = np.concatenate([big, np.array([tiny_triangle(x, y) for x, y in TINY_SPOTS[:n]]).reshape(-1, 3, 3)])
        scene = soup_scene(tris)
        scene.nodes[0].material.shading = "phong"
        scene.add(wr.PointLight(position=(0.3, 0.2, 1.5), intensity=2.0))
        lit.append(renderer.render(scene, ndc_camera(64, 16), outputs=("color_linear", "triangle_id")))
        lists.append(shade_lists(renderer))
    # 16 x 8 blocks, all coherent with big alone; the tiny triangles move one block (and no
    # other) through the pair, few and pixel lists (pixel, coherent, pair, few)
    assert lists == [(0, 128, 0, 0), (0, 127, 1, 0), (0, 127, 0, 1), (0, 127, 0, 1), (1, 127, 0, 0)]
    ids = lit[-1].triangle_id
    assert [ids[y, x] for x, y in TINY_SPOTS] == [1, 2, 3, 4] and (ids > 0).sum() == 4
    assert len(np.unique(lit[0].color_linear[..., 0])) > 100     # lit pixel by pixel
    big_only = ids == 0
    for n in range(1, len(lit)):
        assert np.array_equal(lit[0].color_linear[big_only], lit[n].color_linear[big_only]), n
        for x, y in TINY_SPOTS[:n]:
            assert np.array_equal(lit[n].color_linear[y, x], lit[-1].color_linear[y, x]), (n, x, y)


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
def test_few_triangle_blocks_pick_each_pixels_own_triangle(request, which):
    """A block's triangles may differ in everything shade reads: here tiny triangles of other
    nodes (their own materials: flat and Phong shading, double-sided, other colours and
    speculars) in front of a Phong-shaded, single-sided big one. With one, two and three of
    them (the pair and the few lists) every pixel must shade byte for byte as when a fourth
    puts the block on the pixel list (one thread per pixel)."""
    big = soup_scene(np.array([[[-3, -3, 0.5], [3, -3, 0.5], [0, 3, 0.2]]])).nodes[0].mesh

    def tiny(x: int, y: int) -> wr.Mesh:
        """Wound clockwise: seen from behind, so double-sided lighting flips its normal."""
        return wr.Mesh.from_arrays(tiny_triangle(x, y, clockwise=True), np.array([[0, 1, 2]]))

    materials = [wr.Material(color=(0.1, 0.3, 0.9), shading="flat", ks=0.9, specular=(0.2, 1.0, 0.2),
                             double_sided=True),
                 wr.Material(color=(0.9, 0.9, 0.1), double_sided=True),
                 wr.Material(color=(0.2, 0.9, 0.4), shading="phong", ks=0.6, shininess=5.0, double_sided=True),
                 wr.Material(color=(0.6, 0.1, 0.6), double_sided=True)]
    renderer = request.getfixturevalue(which)
    frames, lists = [], []
    for n in range(1, len(TINY_SPOTS) + 1):
        scene = wr.Scene()
        scene.add(big, material=wr.Material(color=(0.8, 0.3, 0.2), shading="phong", ks=0.5))
        for (x, y), m in zip(TINY_SPOTS[:n], materials[:n], strict=True):
            scene.add(tiny(x, y), material=m)
        scene.add(wr.PointLight(position=(0.3, 0.2, 1.5), intensity=2.0))
        frames.append(renderer.render(scene, ndc_camera(64, 16), outputs=wr.OUTPUTS))
        lists.append(shade_lists(renderer))
    assert lists == [(0, 127, 1, 0), (0, 127, 0, 1), (0, 127, 0, 1), (1, 127, 0, 0)]
    last = frames[-1]
    assert [last.instance_id[y, x] for x, y in TINY_SPOTS] == [1, 2, 3, 4]
    assert len({last.color[y, x].tobytes() for x, y in TINY_SPOTS}) == 4
    for n, frame in enumerate(frames[:-1], 1):
        same = np.ones((16, 64), bool)
        for x, y in TINY_SPOTS[n:]:
            same[y, x] = False
        for name in ("color", "color_linear", "depth", "normal", "triangle_id", "instance_id"):
            a, b = getattr(frame, name)[same], getattr(last, name)[same]
            assert a.tobytes() == b.tobytes(), (n, name)


@pytest.mark.parametrize("which", ["renderer", pytest.param("renderer32", marks=pytest.mark.slow)])
def test_a_relief_pixel_does_not_shadow_its_neighbour_in_a_block(request, which):
    """A block's thread shades its pixels one after another: the relief hit (and its
    self-shadowing) of a relief-mapped pixel must not carry over to the next pixel of the
    block when that one shows a plain triangle. Tiny plain triangles sit in blocks of a big
    relief-mapped triangle lit at a grazing angle, one per block (the pair list) and two
    (the few list), each after a relief pixel; they must shade as they do when more
    triangles put each block on the pixel list (one thread per pixel)."""
    rng = np.random.default_rng(3)
    hmap = rng.uniform(0, 1, (32, 32)).astype(np.float32)
    big_v = np.array([[-3, -3, 0.5], [3, -3, 0.5], [0, 3, 0.5]])
    big = wr.Mesh.from_arrays(big_v, np.array([[0, 1, 2]]), uvs=(big_v[:, :2] + 3) / 6 * 8)
    relief = wr.Material(color=(0.7, 0.6, 0.5), shading="phong", double_sided=True,
                         relief=wr.Relief(wr.Texture(hmap, srgb=False), depth=0.3, shadow_steps=16))

    spots = [(8 * b + 5, 2 + b % 12) for b in range(8)]     # 2nd column of a 4 x 2 block, rows 2..9
    # more tiny triangles per block: none (pair list), after the spot (few list), and four
    # more filling the block's other row and last column (pixel list)
    extras = [[], [(2, 0)], [(2, 0), (-1, 1), (0, 1), (1, 1), (2, 1)]]
    renderer = request.getfixturevalue(which)
    frames, lists = [], []
    for extra in extras:
        tris = [tiny_triangle(x, y) for x, y in spots]
        tris += [tiny_triangle(x + dx, y + (dy if y % 2 == 0 else -dy)) for x, y in spots for dx, dy in extra]
        scene = wr.Scene()
        scene.add(big, material=relief)
        scene.add(wr.Mesh.from_arrays(np.concatenate(tris), np.arange(3 * len(tris)).reshape(-1, 3)),
                  material=wr.Material(color=(0.2, 0.8, 0.3), double_sided=True))
        scene.add(wr.DirectionalLight(direction=(1, 0.3, -0.4), intensity=2.0))
        frames.append(renderer.render(scene, ndc_camera(64, 16), outputs=wr.OUTPUTS))
        lists.append(shade_lists(renderer))
    assert lists == [(0, 120, 8, 0), (0, 120, 0, 8), (8, 120, 0, 0)]
    assert all(frames[0].instance_id[y, x] == 1 for x, y in spots)
    for frame in frames[:-1]:
        for x, y in spots:
            assert frame.color_linear[y, x].tobytes() == frames[-1].color_linear[y, x].tobytes(), (x, y)


def near_plane_soup(n: int, rng: np.random.Generator) -> tuple[np.ndarray, wr.Scene]:
    """n double-sided triangles with two vertices in front of an eye at the origin looking
    down -z and one behind it: every one crosses the near plane."""
    a = np.c_[rng.uniform(-3, 3, (n, 2)), rng.uniform(-6, -2, n)]            # in front
    b = np.c_[rng.uniform(-3, 3, (n, 2)), rng.uniform(-6, -2, n)]
    c = np.c_[rng.uniform(-0.5, 0.5, (n, 2)), rng.uniform(0.5, 2, n)]          # behind the eye
    tris = np.stack([a, b, c], 1)
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(tris.reshape(-1, 3), np.arange(3 * n).reshape(-1, 3)),
              material=wr.Material(double_sided=True))
    return tris, scene


@pytest.mark.parametrize("which", ["renderer", "renderer32"])
def test_clip_list_overflowing_a_tiny_capacity_grows_and_reruns(request, monkeypatch, which):
    """The fast variant of the next test: two hundred triangles crossing the near plane,
    with a clip list of 16 entries. The frame must report the overflow, grow the clip list
    and re-run, and give exactly the pixels of the frame rendered with room to spare."""
    renderer = request.getfixturevalue(which)
    rng = np.random.default_rng(12)
    n = 200
    cam = wr.Camera.look_at(eye=(0, 0, 0), target=(0, 0, -1), fov_y=60, width=64, height=64, near=0.5, far=50)
    tris, scene = near_plane_soup(n, rng)
    retries = renderer.retries
    want = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    assert renderer.retries == retries
    for name in ("record_capacity", "list_capacity", "chunk_triangles"):
        monkeypatch.setattr(renderer, name, getattr(renderer, name))     # restored after the test
    monkeypatch.setattr(renderer, "clip_capacity", 16)
    got = renderer.render(scene, cam, outputs=("triangle_id",)).triangle_id
    assert renderer.retries > retries and renderer.clip_capacity > 16
    assert np.array_equal(got, want)
    assert (got >= 0).all() and len(np.unique(got)) > 50
    p = np.c_[tris.reshape(-1, 3), np.ones(3 * n)] @ (cam.projection_matrix @ cam.view_matrix).T
    ref = rasterize(p.reshape(n, 3, 4).astype(np.float32), 64, 64)
    assert np.mean(got != ref.ids) < 0.01


@pytest.mark.slow
def test_clip_list_overflow_grows_and_reruns():
    """Thousands of triangles crossing the near plane overflow the initial clip list: the
    renderer must grow it and re-run, and the result must match the reference (float64
    clipping there, so a few edge pixels may differ)."""
    rng = np.random.default_rng(12)
    n = 3000
    cam = wr.Camera.look_at(eye=(0, 0, 0), target=(0, 0, -1), fov_y=60, width=96, height=96, near=0.5, far=50)
    tris, scene = near_plane_soup(n, rng)
    with wr.Renderer() as r:
        got = r.render(scene, cam, outputs=("triangle_id",)).triangle_id
        assert r.retries >= 1 and r.clip_capacity >= n
    p = np.c_[tris.reshape(-1, 3), np.ones(3 * n)] @ (cam.projection_matrix @ cam.view_matrix).T
    ref = rasterize(p.reshape(n, 3, 4).astype(np.float32), 96, 96)
    assert (got >= 0).mean() > 0.5
    assert np.mean(got != ref.ids) < 0.01


def test_vertices_are_uploaded_in_their_first_use_order(renderer):
    """The renderer stores each mesh's vertices in the order its faces first use them (for
    the cache of the passes that gather them), unused ones last: every triangle keeps its
    corners' positions, normals and uvs exactly, and the vertices it stores come in first-use
    order even when the mesh numbers them at random."""
    from wgraster.encode import first_use_order
    rng = np.random.default_rng(5)
    sphere = trimesh.creation.icosphere(subdivisions=2)
    nv = len(sphere.vertices) + 3                       # three vertices no face uses
    perm = rng.permutation(nv)
    positions = np.concatenate([sphere.vertices, rng.uniform(-1, 1, (3, 3))])[np.argsort(perm)]
    faces = perm[sphere.faces]
    normals = positions / np.linalg.norm(positions, axis=1, keepdims=True)
    uvs = rng.uniform(0, 1, (nv, 2))
    mesh = wr.Mesh.from_arrays(positions, faces, normals=normals, uvs=uvs)
    scene = wr.Scene()
    scene.add(mesh, wr.Material(texture=wr.Texture(rng.uniform(0, 1, (4, 4, 3)))))
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    renderer.render(scene, wr.Camera.look_at((0, 0, 4), width=32, height=32))

    def stored(name, dtype, width):
        raw = renderer.read_buffer(name, dtype)
        return raw.reshape(-1, width)

    f = stored("faces", np.uint32, 3)[:mesh.num_triangles]
    np.testing.assert_array_equal(f.ravel()[np.sort(np.unique(f.ravel(), return_index=True)[1])],
                                  np.arange(nv - 3))    # new indices appear in order 0, 1, 2, ...
    for name, data, width in (("positions", mesh.positions, 4), ("normals", mesh.normals, 4),
                              ("uvs", mesh.uvs, 2)):
        got = stored(name, np.float32, width)[:, :data.shape[1]]
        np.testing.assert_array_equal(got[f], data[mesh.faces], err_msg=name)
    order, renumber = first_use_order(mesh.faces, nv)
    assert np.array_equal(order[renumber], np.arange(nv)) and set(order[-3:]) == set(perm[-3:])
    np.testing.assert_array_equal(stored("positions", np.float32, 4)[:nv, :3], mesh.positions[order])
