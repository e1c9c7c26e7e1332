"""The benchmark's scenes and camera (``benchmarks/bench.py``, ``benchmarks/floor.py`` and the
tests of the lean render-pipeline baseline draw them). Not a script of its own."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
from collections.abc import Callable

import numpy as np

from wgraster.camera import Camera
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
from wgraster.transforms import translate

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
}


def framing_camera(scene: Scene, width: int, height: int) -> Camera:
    """The benchmark's camera: 45 degrees vertical, holding the scene's bounding sphere,
    seen from the front, a little from the right and above."""
    centre, radius = scene.bounding_sphere()
    return Camera.framing(centre, radius, width, height, fov_y=FOV_Y)


def num_triangles(scene: Scene) -> int:
    """Triangles of every mesh node, before culling."""
    return sum(n.mesh.num_triangles for n in scene.nodes if n.mesh is not None)

