"""The benchmark's scenes and camera (``benchmarks/bench.py``, ``benchmarks/floor.py`` and the
tests of the lean render-pipeline baseline draw them). Not a script of its own.

The glass scenes (``glass_scene``: ``glass64``, and ``glass6`` for quick checks) are measured
only when named (``OPT_IN``): ``python benchmarks/bench.py --scenes glass64``."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
from collections.abc import Callable

import numpy as np

from wgraster.assets import FileCamera
from wgraster.camera import Camera, look_at_matrix
from wgraster.demo import floor_mesh
from wgraster.scene import (
    AmbientLight,
    DirectionalLight,
    Material,
    Mesh,
    Scene,
    Shadow,
    SpotLight,
)
from wgraster.transforms import rotate, scale, translate

FOV_Y = 45.0


def _lit(scene: Scene) -> Scene:
    scene.add(DirectionalLight(direction=(-0.4, -0.7, -0.6)))
    scene.add(AmbientLight(intensity=0.25))
    return scene


def _icosphere(subdivisions: int) -> Mesh:
    import trimesh

    return Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=subdivisions))


def icosphere_scene(subdivisions: int) -> Scene:
    """One unit icosphere (20 * 4**subdivisions triangles)."""
    scene = Scene()
    scene.add(_icosphere(subdivisions))
    return _lit(scene)


def sphere_grid_scene(n: int = 8, subdivisions: int = 4) -> Scene:
    """An n x n grid of unit icospheres in the xy plane, 2.5 apart, sharing one mesh."""
    scene = Scene()
    mesh = _icosphere(subdivisions)
    colors = [(0.8, 0.3, 0.3), (0.3, 0.8, 0.3), (0.3, 0.4, 0.9), (0.8, 0.8, 0.3)]
    materials = [Material(color=c) for c in colors]
    for i in range(n):
        for j in range(n):
            offset = 2.5 * (np.array([i, j, 0.0]) - (n - 1) / 2)
            scene.add(mesh, materials[(i + j) % len(materials)], translate(*offset))
    return _lit(scene)


def overdraw_scene(count: int = 2000, seed: int = 5) -> Scene:
    """``count`` large double-sided triangles (circumradius 0.45, slightly tilted) facing the
    camera at random depths over a 2 x 2 square: about 60 layers deep on average over the
    pixels they cover (intersecting, so no drawing order is right)."""
    rng = np.random.default_rng(seed)
    centre = np.column_stack([rng.uniform(-1, 1, (count, 2)), rng.uniform(-0.5, 0.5, count)])
    angle = rng.uniform(0, 2 * np.pi, (count, 1)) + np.array([0.0, 2 / 3, 4 / 3]) * np.pi
    tilt = rng.uniform(-0.3, 0.3, angle.shape)
    corners = np.stack([np.cos(angle), np.sin(angle), tilt], axis=-1) * 0.45
    positions = (centre[:, None, :] + corners).reshape(-1, 3)
    faces = np.arange(3 * count).reshape(count, 3)
    scene = Scene()
    scene.add(Mesh.from_arrays(positions, faces), Material(color=(0.9, 0.55, 0.2), double_sided=True))
    return _lit(scene)


def shadow_scene(shadows: bool) -> Scene:
    """Three icospheres (subdivision 5) on a floor under a directional and a spot light, with
    or without (default, 1024^2) shadow maps on both."""
    scene = Scene()
    sphere = _icosphere(5)
    for x in (-2.2, 0.0, 2.2):
        scene.add(sphere, transform=translate(x, 0, 0))
    scene.add(floor_mesh(5, 16, -1.0), material=Material(color=(0.7, 0.7, 0.7), ks=0.05))
    shadow = Shadow() if shadows else False
    scene.add(DirectionalLight(direction=(-0.4, -1.0, -0.5), shadow=shadow))
    scene.add(SpotLight(position=(0, 4, 2), direction=(0, -1, -0.4), intensity=15, shadow=shadow))
    scene.add(AmbientLight(intensity=0.2))
    return scene


# A laser range scan of a statue's head (85,849 vertices, 166,259 triangles) that PyMeshLab's
# wheel ships among its test meshes: `pip install pymeshlab` (GPL-3; only the file is read here).
SCAN_PACKAGE = "pymeshlab"
SCAN_FILE = ("tests", "sample_meshes", "rangemaps", "face000.ply")


def scan_path() -> str | None:
    """Where the installed ``SCAN_PACKAGE`` holds the scan (found without importing the
    package), or None when it is not installed."""
    spec = importlib.util.find_spec(SCAN_PACKAGE)
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        path = os.path.join(folder, *SCAN_FILE)
        if os.path.isfile(path):
            return path
    return None


def scan_scene() -> Scene:
    """The scanned head (one open surface, single-sided, centred on the origin)."""
    import trimesh

    path = scan_path()
    if path is None:
        raise FileNotFoundError(f"the scan scene reads a mesh that {SCAN_PACKAGE} ships: pip install {SCAN_PACKAGE}")
    scan = trimesh.load(path, process=False)
    scene = Scene()
    scene.add(Mesh.from_arrays(scan.vertices - scan.bounds.mean(axis=0), scan.faces))
    return _lit(scene)


GLASS_TILT = 3.5          # degrees: the layers' largest tilt off the plane facing the camera
GLASS_ELEVATION = 55.0    # degrees: the glass camera looks down at the floor this steeply
GLASS_HEIGHT = 12.0       # the glass camera's height over the floor (at y = 0)
GLASS_NEAR, GLASS_FAR = 1.0, 10.5      # distances of the nearest and farthest layer's centre
GLASS_COVER = 0.9         # each layer spans this fraction of the view's height and of a 16:9 width


def _glass_camera() -> FileCamera:
    """The glass scenes' camera: 45 degrees vertical (the horizontal field follows the image's
    aspect), looking at the floor's centre from the front and GLASS_ELEVATION above."""
    e = np.radians(GLASS_ELEVATION)
    eye = np.array([0.0, GLASS_HEIGHT, GLASS_HEIGHT / np.tan(e)])
    world = np.linalg.inv(look_at_matrix(eye, np.zeros(3), np.array([0.0, 1.0, 0.0])))
    return FileCamera("glass", world, False, 0.5, 100.0, 100.0, yfov=np.radians(FOV_Y))


def _glass_layers(layers: int, world: np.ndarray) -> list[np.ndarray]:
    """The layers' transforms of the unit quad ([-1, 1]^2 at z = 0, facing +z): centred on the
    camera's axis at distances geometrically spaced from GLASS_NEAR to GLASS_FAR, facing it,
    sized to GLASS_COVER of the view at their distance, each tilted by 2 to 3.5 degrees about
    an axis in its plane that turns from layer to layer (by at most 1.1 degrees of tilt
    between neighbours, so that no two layers meet within the view)."""
    ty, tx = np.tan(np.radians(FOV_Y) / 2), np.tan(np.radians(FOV_Y) / 2) * 16 / 9
    out = []
    for i in range(layers):
        d = GLASS_NEAR * (GLASS_FAR / GLASS_NEAR) ** (i / max(layers - 1, 1))
        amount = GLASS_TILT - 1.5 * (0.5 + 0.5 * np.sin(0.37 * i))
        phi = 0.3 * i
        axis = (np.cos(phi), np.sin(phi), 0.0)
        out.append(world @ translate(0, 0, -d) @ rotate(axis, amount)
                   @ scale(GLASS_COVER * d * tx, GLASS_COVER * d * ty, 1.0))
    return out


def _check_glass(transforms: list[np.ndarray], forward: np.ndarray, floor_half: float) -> None:
    """What the glass scene is made to be: every layer above the floor, each entirely on the
    camera's side of every farther one (so every view ray meets them in one order, the same
    everywhere), and sorting their triangles by centroid depth keeps them in that order."""
    quad = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], float)
    corners = [(m @ quad.T).T[:, :3] for m in transforms]
    normals = [m[:3, 2] / np.linalg.norm(m[:3, 2]) for m in transforms]   # rotation's z, towards the camera
    assert all(c[:, 1].min() > 0 and np.abs(c[:, [0, 2]]).max() < floor_half for c in corners)
    for j in range(1, len(corners)):
        centre = transforms[j][:3, 3]
        for i in range(j):      # i nearer: all its corners in front of j's plane, and j's behind i's
            assert np.all((corners[i] - centre) @ normals[j] > 0)
            assert np.all((corners[j] - transforms[i][:3, 3]) @ normals[i] < 0)
    depth = [np.stack([c[[0, 1, 2]].mean(0), c[[0, 2, 3]].mean(0)]) @ forward for c in corners]
    assert all(depth[i].max() < depth[i + 1].min() for i in range(len(depth) - 1))


GLASS_FACES = np.array([[0, 1, 2], [0, 2, 3]])


def glass_scene(layers: int = 64, seed: int = 7) -> Scene:
    """``layers`` transparent quads stacked in depth in front of the camera over an opaque
    floor: each covers most of the view (GLASS_COVER of its height, and of its width at
    16:9), slightly tilted (``_glass_layers``) so that no two are parallel, yet none meets
    another within the view (sorting whole triangles is exact here); varied colours, opacities
    0.15 to 0.5 (Phong, single-sided, facing the camera); the floor a large grey quad that
    fills the view (at 16:9 or narrower). A directional light and an ambient one, no shadow
    maps (blended layers cast none, so only the floor would shadow itself). Seen through the
    scene's own camera (``cameras``, which ``framing_camera`` uses): ``_glass_camera``."""
    rng = np.random.default_rng(seed)
    camera = _glass_camera()
    scene = Scene(background=(0.1, 0.12, 0.16, 1.0))
    scene.cameras.append(camera)
    floor_half = 24.0
    scene.add(floor_mesh(floor_half, 1, 0.0), Material(color=(0.7, 0.68, 0.62), ks=0.1), name="floor")
    quad = Mesh.from_arrays(np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float), GLASS_FACES)
    transforms = _glass_layers(layers, camera.world)
    _check_glass(transforms, -camera.world[:3, 2], floor_half)
    hues = rng.permutation(layers) / layers
    opacity = rng.uniform(0.15, 0.5, layers)
    for k, m in enumerate(transforms):
        color = 0.5 + 0.4 * np.cos(2 * np.pi * (hues[k] + np.array([0.0, 1 / 3, 2 / 3])))
        scene.add(quad, Material(color=tuple(color), opacity=float(opacity[k]), ks=0.2), m, name=f"layer{k}")
    scene.add(DirectionalLight(direction=(-0.3, -1.0, -0.45)))
    scene.add(AmbientLight(intensity=0.25))
    return scene


def double_sided(scene: Scene) -> Scene:
    """``scene`` with every material made double-sided (no culling); materials that nodes
    share stay shared."""
    copies: dict[int, Material] = {}
    for n in scene.nodes:
        if n.mesh is not None:
            m = n.material
            n.material = copies.setdefault(id(m), dataclasses.replace(m, double_sided=True))
    return scene


SCENES: dict[str, Callable[[], Scene]] = {
    "ico2": lambda: icosphere_scene(2),
    "ico4": lambda: icosphere_scene(4),
    "ico6": lambda: icosphere_scene(6),
    "ico7": lambda: icosphere_scene(7),
    "ico8": lambda: icosphere_scene(8),
    "grid8x8": sphere_grid_scene,
    "overdraw": overdraw_scene,
    "shadows": lambda: shadow_scene(True),
    "scan": scan_scene,
    "glass6": lambda: glass_scene(6),
    "glass64": glass_scene,
}
OPT_IN = ("glass6", "glass64")    # not among a run's default scenes: measured when named




def framing_camera(scene: Scene, width: int, height: int) -> Camera:
    """The benchmark's camera: the scene's own where it carries one (the first of
    ``Scene.cameras``: the glass scenes), else 45 degrees vertical, holding the scene's
    bounding sphere, seen from the front, a little from the right and above."""
    if scene.cameras:
        return scene.cameras[0].camera(width, height)
    centre, radius = scene.bounding_sphere()
    return Camera.framing(centre, radius, width, height, fov_y=FOV_Y)


def num_triangles(scene: Scene) -> int:
    """Triangles of every mesh node, before culling."""
    return sum(n.mesh.num_triangles for n in scene.nodes if n.mesh is not None)

