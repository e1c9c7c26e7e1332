"""A gallery of the classic algorithms of K. Bouatouch's course "Basic Computer Graphics"
(IRISA), one image each, rendered with wgraster.

    python examples/gallery.py [OUT_DIR]     (default: gallery/)

Writes one PNG per topic and gallery.png, a contact sheet of all of them.
"""

from __future__ import annotations

import os
import sys

import imageio.v3 as iio
import numpy as np
import trimesh

import wgraster as wr
from wgraster.demo import floor_mesh

W, H = 320, 240
SPHERE = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=4))
COARSE = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=1))
BOX = wr.Mesh.from_trimesh(trimesh.creation.box())


def camera(eye=(0, 2.5, 6), target=(0, 0, 0)) -> wr.Camera:
    return wr.Camera.look_at(eye=eye, target=target, fov_y=40, width=W, height=H)


def base(lights=True) -> wr.Scene:
    scene = wr.Scene(background=(0.05, 0.05, 0.08, 1))
    scene.add(floor_mesh(4, 8, -1.0), material=wr.Material(color=(0.6, 0.6, 0.6), ks=0.05))
    if lights:
        scene.add(wr.AmbientLight(intensity=0.2))
        scene.add(wr.DirectionalLight(direction=(-0.5, -1, -0.4), intensity=0.9))
    return scene


def transforms():
    """Scene graph: a vase (sphere) on a commode (box); rotating the commode carries the vase."""
    scene = base()
    commode = scene.add(BOX, material=wr.Material(color=(0.5, 0.3, 0.15)),
                        transform=wr.translate(0, -0.5, 0) @ wr.rotate_y(30) @ wr.scale(2, 1, 1))
    vase = scene.group(transform=wr.scale(0.5, 1, 1), parent=commode)
    scene.add(SPHERE, material=wr.Material(color=(0.2, 0.4, 0.8)),
              transform=wr.translate(0.6, 1.0, 0) @ wr.scale(0.4), parent=vase)
    return scene, camera()


def camera_cop_vrp():
    """The course's camera: COP, VRP, VUP and focal distance d with window half-height h."""
    scene = base()
    for x in (-1.5, 0, 1.5):
        scene.add(SPHERE, material=wr.Material(color=(0.8, 0.5, 0.2)), transform=wr.translate(x, 0, 0) @ wr.scale(0.6))
    cam = wr.Camera.from_cop_vrp(cop=(2, 3, 5), vrp=(0, 0, 0), vup=(0, 1, 0), d=1.0, h=0.45, width=W, height=H)
    return scene, cam


def clipping():
    """Near-plane clipping: the camera's near plane cuts through a box; the cut is clean."""
    scene = base()
    scene.add(BOX, material=wr.Material(color=(0.3, 0.7, 0.4), double_sided=True), transform=wr.scale(3))
    return scene, wr.Camera.look_at(eye=(0.5, 0.3, 1.9), target=(0, 0, 0), width=W, height=H, near=0.6)


def zbuffer():
    """The z-buffer: the depth output, near = bright."""
    scene, cam = transforms()
    return scene, cam, "depth"


def culling():
    """Back-face culling: a double-sided open box shows its inside; a single-sided one hides it."""
    scene = base()
    open_box = trimesh.creation.box()
    open_box.update_faces(np.abs(open_box.face_normals[:, 1] - 1) > 1e-6)   # remove the top
    mesh = wr.Mesh.from_trimesh(open_box)
    scene.add(mesh, material=wr.Material(color=(0.8, 0.3, 0.3), double_sided=True), transform=wr.translate(-1.2, 0, 0))
    scene.add(mesh, material=wr.Material(color=(0.8, 0.3, 0.3)), transform=wr.translate(1.2, 0, 0))
    return scene, camera(eye=(0, 4, 4))


def lights():
    """Ambient, directional, point (1/d^2) and spot lights."""
    scene = base(lights=False)
    scene.add(SPHERE, material=wr.Material(color=(0.8, 0.8, 0.8)), transform=wr.scale(0.8))
    scene.add(wr.AmbientLight(intensity=0.1))
    scene.add(wr.DirectionalLight(direction=(1, -1, 0), color=(0.4, 0.4, 1.0), intensity=0.5))
    scene.add(wr.PointLight(position=(-2, 1, 1.5), color=(1, 0.5, 0.2), intensity=6))
    scene.add(wr.SpotLight(position=(1.5, 3, 1), direction=(-0.3, -1, -0.2), intensity=20, inner_angle=12,
                           outer_angle=20))
    return scene, camera()


def shading_modes():
    """Flat, Gouraud and Phong shading of the same coarse sphere (Gouraud misses highlights)."""
    scene = base()
    for i, mode in enumerate(("flat", "gouraud", "phong")):
        scene.add(COARSE, material=wr.Material(color=(0.7, 0.2, 0.2), ks=0.8, shininess=40, shading=mode),
                  transform=wr.translate(1.6 * (i - 1), 0, 0) @ wr.scale(0.7))
    return scene, camera()


def shadows():
    """Shadow maps: directional (PCF) and a soft area light (PCSS)."""
    scene = base(lights=False)
    scene.add(SPHERE, material=wr.Material(color=(0.8, 0.6, 0.2)), transform=wr.translate(-1, 0, 0) @ wr.scale(0.6))
    scene.add(BOX, material=wr.Material(color=(0.3, 0.6, 0.8)), transform=wr.translate(1, -0.5, 0))
    scene.add(wr.AmbientLight(intensity=0.15))
    scene.add(wr.DirectionalLight(direction=(-0.6, -1, -0.3), intensity=0.6, shadow=True))
    scene.add(wr.AreaLight(position=(0.5, 3, 1), shape="disc", size=1.2, intensity=2.0, shadow=True))
    return scene, camera()


def checker(n=256, k=16):
    c = ((np.indices((n, n)) // k).sum(0) % 2).astype(np.float64)
    return np.stack([0.9 * c + 0.1, 0.3 + 0.4 * c, 0.2 + 0.0 * c], -1)


def textured_quad(material: wr.Material, tilt=-60):
    quad = wr.Mesh.from_arrays([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                               uvs=[[0, 0], [1, 0], [1, 1], [0, 1]])
    scene = wr.Scene(background=(0.05, 0.05, 0.08, 1))
    scene.add(quad, material=material, transform=wr.rotate_x(tilt) @ wr.scale(2))
    scene.add(wr.AmbientLight(intensity=0.15))
    scene.add(wr.DirectionalLight(direction=(-1, -0.6, -0.5), intensity=1.0))
    return scene, wr.Camera.look_at(eye=(0, 1.5, 3.5), target=(0, 0, 0), width=W, height=H)


def textures():
    """Classical texturing: the texture is K_D; trilinear mipmaps, perspective-correct."""
    return textured_quad(wr.Material(texture=wr.Texture(checker()), ks=0.1))


def bump():
    """Bump mapping (Blinn): the normal follows the height map's derivatives; the geometry stays flat."""
    y, x = np.indices((256, 256)) / 256
    h = 0.5 + 0.5 * np.sin(2 * np.pi * 8 * x) * np.sin(2 * np.pi * 8 * y)
    return textured_quad(wr.Material(color=(0.7, 0.7, 0.8), ks=0.5, bump_map=wr.Texture(h, srgb=False),
                                     bump_strength=0.03))


def relief():
    """Displacement by ray-marching the height field (relief mapping) with self-shadowing."""
    y, x = np.indices((256, 256)) / 256
    bricks = ((np.abs((x * 4) % 1 - 0.5) < 0.42) & (np.abs((y * 8 + 0.5 * (np.floor(x * 4) % 2)) % 1 - 0.5) < 0.38))
    return textured_quad(wr.Material(texture=wr.Texture(checker(256, 256) * 0 + (0.7, 0.35, 0.25)), ks=0.1,
                                     relief=wr.Relief(wr.Texture(bricks.astype(float), srgb=False), depth=0.08)))


def normal_map():
    """Tangent-space normal map: a field of hemispherical dimples, as normals, on a flat quad."""
    y, x = (np.indices((256, 256)) + 0.5) / 256
    u, v = (x * 8) % 1 - 0.5, (y * 8) % 1 - 0.5
    r2 = np.clip((u * u + v * v) / 0.16, 0, 1)
    n = np.stack([u * (r2 < 1), -v * (r2 < 1), np.ones_like(u)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return textured_quad(wr.Material(color=(0.6, 0.7, 0.9), ks=0.6, shininess=64,
                                     normal_map=wr.Texture((n + 1) / 2, srgb=False)))


def displacement():
    """Geometric displacement: the quad is tessellated and its vertices moved before visibility
    (true silhouettes and shadows)."""
    y, x = (np.indices((128, 128)) + 0.5) / 128
    h = 0.5 + 0.5 * np.sin(2 * np.pi * 3 * x) * np.sin(2 * np.pi * 3 * y)
    scene, cam = textured_quad(wr.Material(color=(0.8, 0.6, 0.4), ks=0.2,
                                           displacement=wr.Displacement(wr.Texture(h, srgb=False), scale=0.25,
                                                                        tessellation=48)))
    scene.lights[1].shadow = wr.Shadow(resolution=1024)
    return scene, cam


def antialiasing():
    """Anti-aliasing: 1, 4 and 16 samples per pixel (left to right), a silhouette zoomed 4x;
    colour resolved in linear radiance."""
    scene = wr.Scene(background=(0.9, 0.9, 0.85, 1))
    scene.add(BOX, material=wr.Material(color=(0.1, 0.2, 0.5), shading="flat"),
              transform=wr.rotate_z(17) @ wr.rotate_y(25) @ wr.scale(1.6))
    scene.add(wr.AmbientLight(intensity=0.3))
    scene.add(wr.DirectionalLight(direction=(-0.5, -1, -0.4), intensity=0.9))
    return scene, camera(eye=(0, 0.8, 5.0)), "samples"


def transparency():
    """Transparency: coloured glass panes at angles over a checkerboard, crossing each other;
    every layer sorted per pixel and composited front to back (exact, order-independent)."""
    scene, cam = textured_quad(wr.Material(texture=wr.Texture(checker(256, 32)), ks=0.1), tilt=-90)
    scene.nodes[0].transform = wr.translate(0, -0.6, 0) @ wr.rotate_x(-90) @ wr.scale(2.2)
    pane = wr.Mesh.from_arrays([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    panes = (((0.9, 0.15, 0.1), 0.45, -0.75, 30), ((0.1, 0.5, 0.95), 0.4, -0.1, -35),
             ((0.2, 0.85, 0.3), 0.5, 0.55, 40), ((0.95, 0.8, 0.1), 0.35, 0.95, -20))
    for color, opacity, x, angle in panes:
        scene.add(pane, material=wr.Material(color=color, opacity=opacity, ks=0.6, shininess=64, double_sided=True),
                  transform=wr.translate(x, 0.15, 0) @ wr.rotate_y(angle) @ wr.scale(0.75, 0.7, 1))
    scene.lights[1] = wr.DirectionalLight(direction=(0.5, -0.8, -1), intensity=1.0, shadow=wr.Shadow(resolution=1024))
    return scene, cam


ANTIALIASING = ((1, 4, 16), (92, 64), 4)    # sample counts; crop corner (x, y); zoom


def sample_strips(r: wr.Renderer, scene: wr.Scene, cam: wr.Camera) -> np.ndarray:
    """The antialiasing topic's tile: a crop of the image at each sample count, zoomed, side
    by side."""
    counts, (x0, y0), zoom = ANTIALIASING
    w, h = W // len(counts) // zoom, H // zoom
    strips = [r.render(scene, cam, "color", samples=n).color[y0:y0 + h, x0:x0 + w] for n in counts]
    tile = np.concatenate([s.repeat(zoom, 0).repeat(zoom, 1) for s in strips], 1)
    return np.pad(tile, ((0, 0), (0, W - tile.shape[1]), (0, 0)), constant_values=255)


TOPICS = [transforms, camera_cop_vrp, clipping, zbuffer, culling, lights, shading_modes, shadows,
          textures, bump, normal_map, relief, displacement, antialiasing, transparency]


def main(out_dir: str = "gallery") -> None:
    os.makedirs(out_dir, exist_ok=True)
    tiles = []
    with wr.Renderer() as r:
        for topic in TOPICS:
            spec = topic()
            scene, cam = spec[:2]
            frame = r.render(scene, cam, outputs=("color", "depth"))
            img = frame.color
            if spec[2:] == ("samples",):
                img = sample_strips(r, scene, cam)
            elif spec[2:] == ("depth",):   # show the depth buffer
                d = frame.depth
                hit = np.isfinite(d)
                g = np.zeros(d.shape)
                g[hit] = 1 - (d[hit] - d[hit].min()) / max(np.ptp(d[hit]), 1e-9)
                img = np.dstack([np.round(g * 255).astype(np.uint8)] * 3 + [np.full(d.shape, 255, np.uint8)])
            iio.imwrite(os.path.join(out_dir, f"{topic.__name__}.png"), img)
            tiles.append(img)
            print(f"{topic.__name__:15s} {topic.__doc__.splitlines()[0]}")
    while len(tiles) % 4:
        tiles.append(np.full_like(tiles[0], 13) | np.array([0, 0, 0, 255], np.uint8))
    rows = [np.concatenate(tiles[i:i + 4], 1) for i in range(0, len(tiles), 4)]
    iio.imwrite(os.path.join(out_dir, "gallery.png"), np.concatenate(rows, 0))


if __name__ == "__main__":
    main(*sys.argv[1:])
