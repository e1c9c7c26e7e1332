"""Objects changed after they were made are checked again at render, with the errors their
constructors give (issue 21, item 5); float fields must be finite as float32; and scenes of
any size are framed (issue 21, item 10)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

import wgraster as wr

NAN, INF, BIG = float("nan"), float("inf"), 1e39      # BIG: finite in float64, inf in float32
HEIGHT = wr.Texture(np.full((4, 4), 0.5), srgb=False)


def quad() -> wr.Mesh:
    return wr.Mesh.from_arrays([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                               uvs=[[0, 0], [1, 0], [1, 1], [0, 1]])


def world() -> tuple[wr.Scene, wr.Camera, dict]:
    """A valid scene holding one of every kind of object that validate() checks."""
    scene = wr.Scene()
    relief, displacement = wr.Relief(HEIGHT), wr.Displacement(HEIGHT, tessellation=2)
    material = wr.Material(relief=relief)
    node = scene.add(quad(), material=material, name="relief")
    scene.add(quad(), material=wr.Material(displacement=displacement), transform=wr.translate(0, 0, -1))
    shadow = wr.Shadow(resolution=16)
    lights = {"ambient": wr.AmbientLight(intensity=0.1),
              "directional": wr.DirectionalLight(direction=(0, -1, -1), shadow=shadow),
              "point": wr.PointLight(position=(0, 2, 2)),
              "spot": wr.SpotLight(position=(0, 2, 2)),
              "area": wr.AreaLight(position=(0, 2, 2))}
    for light in lights.values():
        scene.add(light)
    camera = wr.Camera.look_at((0, 0, 3), width=16, height=16)
    return scene, camera, {"material": material, "relief": relief, "displacement": displacement,
                           "shadow": shadow, "node": node, "camera": camera, **lights}


# (object, field, value): every mutation of the issue, and a bad value of every field kind
MUTATIONS = [
    ("material", "color", (NAN, 0, 0)), ("material", "color", (BIG, 1, 1)), ("material", "specular", (1, 2)),
    ("material", "emission", (0, 0, NAN)), ("material", "ka", -1.0), ("material", "kd", INF),
    ("material", "ks", "0.3"), ("material", "shininess", BIG), ("material", "bump_strength", NAN),
    ("material", "shading", "toon"), ("material", "shading", ["phong"]), ("material", "texture", "bricks.png"),
    ("material", "relief", HEIGHT), ("material", "displacement", wr.Displacement(HEIGHT)),
    ("relief", "depth", -0.1), ("relief", "depth", BIG), ("relief", "linear_steps", 0),
    ("relief", "binary_steps", 2.5), ("relief", "map", None),
    ("displacement", "scale", NAN), ("displacement", "scale", BIG), ("displacement", "tessellation", 0),
    ("shadow", "resolution", 100), ("shadow", "pcf", 0), ("shadow", "pcf", 2.5),
    ("shadow", "normal_offset", INF), ("shadow", "light_offset", BIG),
    ("ambient", "intensity", NAN), ("ambient", "color", (1, 1)),
    ("directional", "direction", (0, 0, 0)), ("directional", "direction", (NAN, 1, 0)),
    ("directional", "color", (NAN, 1, 1)), ("directional", "intensity", BIG), ("directional", "shadow", "yes"),
    ("point", "position", (BIG, 0, 0)), ("point", "intensity", None),
    ("spot", "inner_angle", 40.0), ("spot", "outer_angle", 95.0), ("spot", "exponent", NAN),
    ("spot", "direction", (0, 0, 0)),
    ("area", "size", -1.0), ("area", "size", (1.0, BIG)), ("area", "shape", "hexagon"),
    ("area", "samples", 2.5), ("area", "tangent", (0, -1, 0)), ("area", "position", (0, NAN, 0)),
    ("node", "transform", np.eye(3)), ("node", "transform", np.full((4, 4), NAN)), ("node", "material", None),
    ("node", "mesh", "bunny.obj"),
    ("camera", "width", 0), ("camera", "height", 2.5), ("camera", "width", "640"),
    ("camera", "view_matrix", np.full((4, 4), BIG)), ("camera", "projection_matrix", np.eye(3)),
    ("camera", "near", NAN),
]


def _label(value) -> str:
    """A test id that is the same in every process (no object addresses)."""
    if isinstance(value, np.ndarray):
        return f"array{value.shape}"
    return repr(value) if isinstance(value, (int, float, str, tuple, list)) else type(value).__name__


@pytest.mark.parametrize("target, field, value", MUTATIONS,
                         ids=[f"{t}.{f}={_label(v)}" for t, f, v in MUTATIONS])
def test_a_mutated_field_fails_by_render_with_the_constructors_error(renderer, target, field, value):
    """Constructing with the bad value and assigning it to a valid object, then rendering,
    raise the same exception with the same message (never ZeroDivisionError, IndexError,
    AttributeError or a wgpu error from deep inside the frame)."""
    scene, camera, objects = world()
    obj = objects[target]
    with pytest.raises((ValueError, TypeError)) as made:
        dataclasses.replace(obj, **{field: value})
    with pytest.raises((ValueError, TypeError)) as rendered:
        setattr(obj, field, value)
        renderer.render(scene, camera)
    assert (type(rendered.value), str(rendered.value)) == (type(made.value), str(made.value))


def test_values_beyond_float32_are_refused_at_construction():
    """Finite in float64, inf on the GPU: Material(color=(1e39, 1, 1)) used to put inf in the
    output."""
    with pytest.raises(ValueError, match="color must be three finite numbers within float32 range"):
        wr.Material(color=(BIG, 1, 1))
    with pytest.raises(ValueError, match="camera matrices must be finite"):
        wr.Camera(np.eye(4) * BIG, np.eye(4), 8, 8, 0.1, 10.0)
    edge = float(np.finfo(np.float32).max)
    assert wr.Material(color=(edge, 0, 0)).color == (edge, 0.0, 0.0)


def test_arrays_edited_in_place_fail_by_render_with_the_constructors_error(renderer):
    """Matrices and mesh arrays can change without an assignment; the camera and nodes are
    checked at every render, a mesh at every upload (after touch())."""
    scene, camera, objects = world()
    camera.view_matrix[0, 0] = NAN
    with pytest.raises(ValueError) as made:
        wr.Camera(camera.view_matrix, camera.projection_matrix, 16, 16, 0.1, 100.0)
    with pytest.raises(ValueError) as rendered:
        renderer.render(scene, camera)
    assert str(rendered.value) == str(made.value)

    scene, camera, objects = world()
    objects["node"].transform[1, 3] = INF
    with pytest.raises(ValueError) as made:
        wr.Node(transform=objects["node"].transform, name="relief")
    with pytest.raises(ValueError) as rendered:
        renderer.render(scene, camera)
    assert str(rendered.value) == str(made.value)

    edits = {"positions": (0, 1, NAN), "faces": (1, 2, 7), "normals": (2, 0, INF), "uvs": (3, 1, NAN)}
    for name, (row, col, value) in edits.items():
        scene, camera, objects = world()
        mesh = objects["node"].mesh
        arrays = {k: getattr(mesh, k).copy() for k in edits}
        arrays[name][row, col] = value
        with pytest.raises(ValueError) as made:
            wr.Mesh.from_arrays(**arrays)
        getattr(mesh, name)[row, col] = value
        mesh.touch()
        with pytest.raises(ValueError) as rendered:
            renderer.render(scene, camera)
        assert str(rendered.value) == str(made.value), name


def test_scene_lists_holding_other_things_are_refused(renderer):
    scene, camera, _ = world()
    scene.lights.append("sun")
    with pytest.raises(TypeError, match="scene.lights holds a str, not a light"):
        renderer.render(scene, camera)
    scene, camera, _ = world()
    scene.nodes.append(quad())
    with pytest.raises(TypeError, match="scene.nodes holds a Mesh, not a wgraster.Node"):
        renderer.render(scene, camera)


def test_valid_mutations_render_as_the_same_values_given_at_construction(renderer):
    """A field assigned after construction is normalised at render as the constructor
    normalises it (``shadow=True`` becomes a Shadow, a direction becomes unit, a list colour
    a tuple), and the frame is the one the constructed objects give, byte for byte."""
    box = wr.Mesh.from_trimesh(trimesh.creation.box())
    camera = wr.Camera.look_at((2, 1.5, 3), width=32, height=32)

    def frame(material: wr.Material, light: wr.DirectionalLight) -> wr.Frame:
        scene = wr.Scene()
        scene.add(box, material=material)
        scene.add(quad(), transform=wr.translate(0, -0.5, 0) @ wr.rotate_x(-90) @ wr.scale(3))
        scene.add(light)
        return renderer.render(scene, camera, outputs=("color", "depth"))

    want = frame(wr.Material(color=[0.2, 0.5, 0.9], shading="flat"),
                 wr.DirectionalLight(direction=(0.5, -2, -1), shadow=True))
    material, light = wr.Material(), wr.DirectionalLight()
    material.color, material.shading = [0.2, 0.5, 0.9], "flat"
    light.direction, light.shadow = (0.5, -2, -1), True      # shadow=True: an AttributeError before
    got = frame(material, light)
    assert isinstance(light.shadow, wr.Shadow) and material.color == (0.2, 0.5, 0.9)
    assert light.direction == wr.DirectionalLight(direction=(0.5, -2, -1)).direction
    assert got.color.tobytes() == want.color.tobytes() and got.depth.tobytes() == want.depth.tobytes()


def test_validate_is_idempotent_bit_for_bit():
    """validate() runs at every frame: unit vectors, once normalised, never move again."""
    rng = np.random.default_rng(21)
    for d, t in zip(rng.normal(size=(500, 3)) * 10.0 ** rng.uniform(-150, 150, (500, 1)),
                    rng.normal(size=(500, 3)), strict=True):
        light = wr.AreaLight(direction=d, tangent=t)
        first = (light.direction, light.tangent, light.size)
        for _ in range(3):
            light.validate()
        assert (light.direction, light.tangent, light.size) == first
        assert abs(np.linalg.norm(light.direction) - 1) < 2e-15 and abs(np.dot(light.direction, light.tangent)) < 2e-15
    camera = wr.Camera.look_at((1, 2, 3), width=8, height=8)
    view = camera.view_matrix
    camera.validate()
    assert camera.view_matrix is view       # kept: edits the user makes to it in place count


# -- item 10: framing at any scale, bounds of removed nodes -----------------------------------

def _framed_ids(renderer: wr.Renderer, size: float) -> np.ndarray:
    ball = trimesh.creation.icosphere(subdivisions=2)
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays((ball.vertices + (0.3, -0.2, 0.1)) * size, ball.faces))
    camera = wr.Camera.framing(*scene.bounding_sphere(), 64, 48)
    return renderer.render(scene, camera, outputs=("triangle_id",)).triangle_id


@pytest.mark.parametrize("size", [1e-9, 2.0 ** -30, 1e-7])
def test_a_nanometre_mesh_is_framed_like_a_metre_one(renderer, size):
    """bounding_sphere clamped the radius to >= 1e-6, so a mesh in metres of micron size or
    less came out as a speck (or not at all)."""
    want = _framed_ids(renderer, 1.0)
    assert (want >= 0).mean() > 0.5
    assert np.array_equal(_framed_ids(renderer, size), want)


def test_bounding_sphere_floor_is_relative_and_a_point_is_refused():
    """The smallest radius is what float32 resolves at the centre; a scene of one point has
    nothing to frame."""
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays([[0, 0, 0], [1e-12, 0, 0], [0, 1e-12, 0]], [[0, 1, 2]]),
              transform=wr.translate(1e6, 0, 0))
    assert scene.bounding_sphere()[1] == np.spacing(np.float32(1e6)) == 0.0625
    point = wr.Scene()
    point.add(wr.Mesh.from_arrays([[2, 3, 4]] * 3, [[0, 1, 2]]))
    with pytest.raises(ValueError, match="nothing to frame: all its vertices lie at one point"):
        point.bounding_sphere()


def test_bounds_forget_nodes_removed_from_the_scene():
    scene = wr.Scene()
    keep = scene.add(quad(), transform=wr.translate(5, 0, 0))
    for k in range(100):
        scene.add(quad(), transform=wr.translate(-10 - k, 0, 0))
    assert scene.bounds()[0][0] == -110
    del scene.nodes[1:]
    lo, hi = scene.bounds()
    assert (lo.tolist(), hi.tolist()) == ([4, -1, 0], [6, 1, 0])
    assert list(scene._vertex_bounds) == [id(keep)]
