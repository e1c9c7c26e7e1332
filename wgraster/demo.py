"""The built-in demo scene: the shading of Bouatouch's course (Basic Computer Graphics) on three
spheres and a floor."""

from __future__ import annotations

import numpy as np
import trimesh

from .camera import Camera
from .scene import AmbientLight, DirectionalLight, Material, Mesh, PointLight, Scene, SpotLight
from .transforms import translate

BACKGROUND = (0.05, 0.06, 0.09, 1.0)  # opaque dark blue (sRGB), also the CLI's for mesh files


def floor_mesh(half: float = 6.0, n: int = 24, y: float = -1.0) -> Mesh:
    """A square floor of n x n quads at height y, facing +y."""
    u = np.linspace(-half, half, n + 1)
    gx, gz = np.meshgrid(u, u)
    pos = np.stack([gx.ravel(), np.full(gx.size, y), gz.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3),
                            np.stack([a, c, b], -1).reshape(-1, 3)])
    return Mesh.from_arrays(pos, faces)


def demo_scene(width: int = 800, height: int = 480) -> tuple[Scene, Camera]:
    """Flat, Gouraud and Phong spheres (left to right) on a floor, lit by a directional,
    a point, a spot and an ambient light."""
    scene = Scene(background=BACKGROUND)
    coarse = Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))
    fine = Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=5))
    spheres = [("flat", coarse, (0.85, 0.25, 0.15)), ("gouraud", coarse, (0.2, 0.6, 0.25)),
               ("phong", fine, (0.2, 0.35, 0.85))]
    for i, (mode, mesh, color) in enumerate(spheres):
        scene.add(mesh, material=Material(color=color, ka=0.2, kd=0.7, ks=0.6, shininess=48,
                                          shading=mode),
                  transform=translate(2.4 * (i - 1), 0.0, 0.0), name=f"{mode} sphere")
    scene.add(floor_mesh(), material=Material(color=(0.7, 0.7, 0.65), ka=0.2, kd=0.8, ks=0.1,
                                             shininess=8), name="floor")
    scene.add(AmbientLight(intensity=0.25))
    scene.add(DirectionalLight(direction=(-0.4, -1.0, -0.6), intensity=0.6))
    scene.add(PointLight(position=(-2.5, 2.5, 3.0), color=(1.0, 0.85, 0.7), intensity=8.0))
    scene.add(SpotLight(position=(2.4, 4.5, 1.5), direction=(0.0, -1.0, -0.3), color=(0.7, 0.8, 1.0),
                        intensity=18.0, inner_angle=14, outer_angle=24))
    camera = Camera.look_at(eye=(0.0, 2.2, 7.5), target=(0.0, -0.2, 0.0), fov_y=40,
                            width=width, height=height, near=0.1, far=50)
    return scene, camera
