"""What the re-validation at every render costs on the host: ``Scene.validate()`` (every
light, node and mesh node's material), ``Camera.validate()``, and ``Mesh.validate()``
(run only when a mesh is uploaded).

    python benchmarks/validation_cost.py [--nodes N ...] [--reps R]

For each N: a scene of N mesh nodes sharing one material (and N with a material each),
five lights; best of R calls. No test asserts a time.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import trimesh

import wgraster as wr


def best_us(fn: Callable[[], object], reps: int) -> float:
    """Best wall time of ``reps`` calls, in microseconds."""
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e6


def scene_of(nodes: int, shared: bool) -> wr.Scene:
    mesh = wr.Mesh.from_trimesh(trimesh.creation.box())
    scene = wr.Scene()
    material = wr.Material()
    for k in range(nodes):
        scene.add(mesh, material=material if shared else wr.Material(), transform=wr.translate(k, 0, 0))
    for light in (wr.AmbientLight(intensity=0.2), wr.DirectionalLight(shadow=True), wr.PointLight(),
                  wr.SpotLight(), wr.AreaLight()):
        scene.add(light)
    return scene


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=[1, 100, 10000])
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"{'nodes':>7} {'shared material us':>19} {'own materials us':>17} {'us per node':>12}")
    for n in args.nodes:
        shared = best_us(scene_of(n, True).validate, args.reps)
        own = best_us(scene_of(n, False).validate, args.reps)
        print(f"{n:>7} {shared:>19.0f} {own:>17.0f} {own / n:>12.1f}")
    camera = wr.Camera.look_at((0, 0, 3))
    print(f"Camera.validate: {best_us(camera.validate, args.reps * 20):.1f} us")
    ball = trimesh.creation.icosphere(subdivisions=7)      # 327,680 triangles
    mesh = wr.Mesh.from_arrays(ball.vertices, ball.faces, uvs=np.zeros((len(ball.vertices), 2)))
    print(f"Mesh.validate, {mesh.num_triangles} triangles: {best_us(mesh.validate, args.reps) / 1e3:.1f} ms")


if __name__ == "__main__":
    main()
