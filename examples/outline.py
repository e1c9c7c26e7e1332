"""A post-process pass of one's own: outlines around every object, drawn after shading from
the visibility buffer (which triangle, hence which scene node, each pixel shows).

    python examples/outline.py [OUT.png]     (default: outline.png)

Two passes from ``outline.wgsl`` beside this script (its ``#ifdef NODES`` selects the
first), added to the frame plan after ``shade`` with ``Renderer.add_pass``. They bind
wgraster's buffers by name (``frame``, ``vis``, ``faces``, ``vert_instance``, ``instances``,
``out_color``) and buffers of their own: ``nodes`` (one int32 per pixel, written by the first
and read by the second), ``edges`` (one uint32 per pixel, read back into ``frame.buffers``)
and ``style`` (the outline colour, written every frame). Prints the passes' times with the
others (``profile=True``).
"""

from __future__ import annotations

import os
import sys

import numpy as np
import trimesh

import wgraster as wr

HERE = os.path.dirname(os.path.abspath(__file__))


def outline_passes(width: int = 1, color=(0.02, 0.02, 0.02, 1.0)) -> list[wr.Pass]:
    """The two passes of the outline, to add in this order: ``outline_nodes`` (the node each
    pixel shows, into its buffer ``nodes``) and ``outline`` (``width`` pixels: the half-width
    of the window; ``color``: sRGB RGBA), both from ``outline.wgsl``."""
    wgsl = os.path.join(HERE, "outline.wgsl")
    return [wr.Pass("outline_nodes", wgsl, after="shade", defines={"NODES"},
                    buffers={"nodes": wr.Buffer(np.int32, "pixels")}),
            wr.Pass("outline", wgsl, after="outline_nodes", defines={f"OUTLINE_WIDTH={int(width)}"},
                    buffers={"edges": wr.Buffer(np.uint32, "pixels"),
                             "style": wr.Buffer(np.float32, data=np.asarray(color, np.float32))})]


def scene() -> tuple[wr.Scene, wr.Camera]:
    """Three overlapping objects on a floor, and a camera that frames them."""
    s = wr.Scene(background=(0.92, 0.92, 0.9, 1))
    s.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3)),
          material=wr.Material(color=(0.8, 0.3, 0.1), ks=0.4, shininess=32), transform=wr.translate(-0.8, 0, 0))
    s.add(wr.Mesh.from_trimesh(trimesh.creation.box(extents=(1.2, 1.2, 1.2))),
          material=wr.Material(color=(0.2, 0.5, 0.8), shading="flat"),
          transform=wr.translate(0.7, -0.1, -0.5) @ wr.rotate_y(30))
    s.add(wr.Mesh.from_trimesh(trimesh.creation.cylinder(radius=0.35, height=1.8)),
          material=wr.Material(color=(0.3, 0.7, 0.3)), transform=wr.translate(0.1, 0, 0.9) @ wr.rotate_x(90))
    s.add(wr.DirectionalLight(direction=(0.4, -0.8, -0.6)))
    s.add(wr.AmbientLight(intensity=0.25))
    return s, wr.Camera.look_at((0, 2.2, 5.0), (0, 0, 0), fov_y=40, width=640, height=400)


def main(out: str = "outline.png") -> None:
    s, camera = scene()
    with wr.Renderer() as renderer:
        for p in outline_passes(width=1):
            renderer.add_pass(p)
        renderer.render(s, camera)                       # compiles the passes once
        frame = renderer.render(s, camera, profile=True, read=["edges"])
    frame.save(out)
    print(f"wrote {out}: {int(frame.buffers['edges'].sum())} outline pixels")
    for name, ms in frame.timings.items():
        print(f"  {name:<16} {ms:8.2f} ms")


if __name__ == "__main__":
    main(*sys.argv[1:2])
