"""A shading model of one's own: cel (toon) shading in place of the Phong illumination model,
by replacing the shared WGSL module ``lighting`` that ``shade`` (and ``light_vertices``)
import with ``toon_lighting.wgsl`` beside this script. Renders the scene with both and writes
them side by side.

    python examples/toon.py [OUT.png]     (default: toon.png)

``Renderer.compare`` renders the built-in frame and the variant's, and says how many pixels
differ; ``Renderer.replace_shader("lighting", path)`` would make the swap permanent.
"""

from __future__ import annotations

import os
import sys

import imageio.v3 as iio
import numpy as np
import trimesh

import wgraster as wr

HERE = os.path.dirname(os.path.abspath(__file__))
TOON = os.path.join(HERE, "toon_lighting.wgsl")


def scene() -> tuple[wr.Scene, wr.Camera]:
    """A sphere and a torus under a key light, a dim fill light and ambient light."""
    s = wr.Scene(background=(0.95, 0.93, 0.88, 1))
    s.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=4)),
          material=wr.Material(color=(0.85, 0.35, 0.2), ks=0.6, shininess=40), transform=wr.translate(-0.9, 0, 0))
    s.add(wr.Mesh.from_trimesh(trimesh.creation.torus(major_radius=0.7, minor_radius=0.25)),
          material=wr.Material(color=(0.25, 0.5, 0.85), ks=0.6, shininess=40),
          transform=wr.translate(0.9, 0, 0) @ wr.rotate_x(60))
    s.add(wr.DirectionalLight(direction=(0.5, -0.7, -0.6), intensity=0.85))
    s.add(wr.DirectionalLight(direction=(-0.6, -0.2, -0.4), intensity=0.25))
    s.add(wr.AmbientLight(intensity=0.2))
    return s, wr.Camera.look_at((0, 1.0, 4.2), (0, 0, 0), fov_y=40, width=480, height=320)


def main(out: str = "toon.png") -> None:
    s, camera = scene()
    with wr.Renderer() as renderer:
        cmp = renderer.compare(s, camera, {"lighting": TOON}, outputs=("color",))
    iio.imwrite(out, np.concatenate([cmp.builtin.color, cmp.variant.color], axis=1))
    print(f"wrote {out} (Phong | toon): {cmp.differing['color']} of {camera.width * camera.height} pixels differ")


if __name__ == "__main__":
    main(*sys.argv[1:2])
