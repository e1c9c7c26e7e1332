"""Benchmark: many views of one mesh, rendered and saved (colour, depth, normals and ids).

Rows, each on the same views (an orbit around the mesh) and in one run:

- ``loop + Pillow PNG``: the hand-written loop ``render`` + ``save_outputs`` per view, with
  PNGs written by Pillow (imageio's default writer, what ``save_outputs`` used before it
  wrote PNGs itself);
- ``loop``: the same loop with wgraster's own PNG writer;
- ``render`` and ``render_views``: the frames alone, by separate ``render`` calls and by one
  ``render_views`` (no saving);
- ``save_outputs``: the saving alone, per view;
- ``render_many W x T``: ``render_many`` with W local worker processes (0: this process),
  each with T lavapipe threads (``LP_NUM_THREADS``), wall clock of the whole call, worker
  start and shader compilation included.

Each row runs in a process of its own and includes loading the scene and creating its
Renderer (and so compiling the passes), as a script would; one row is run first, untimed,
so that every row finds Mesa's shader cache as warm.

    python benchmarks/batch_bench.py [--views 24] [--size 512x512] [--scene sphere100k|PATH]
                                     [--configs 0x2,1x2,2x1,...]

The machine should be otherwise idle: the workers x threads rows compete for its cores.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import imageio.v3 as iio
import numpy as np
import trimesh

import wgraster as wr
import wgraster.frame as frame_module
from wgraster.batch import camera_lights
from wgraster.cli import parse_size

SPHERE_SEGMENTS = 159     # a UV sphere of 159 x 159 segments: 100,172 triangles


def scene_file(name: str, folder: str) -> str:
    """The mesh file of the benchmark: ``sphere100k`` (written into ``folder``) or a path."""
    if name != "sphere100k":
        return name
    path = os.path.join(folder, "sphere100k.ply")
    trimesh.creation.uv_sphere(count=[SPHERE_SEGMENTS, SPHERE_SEGMENTS]).export(path)
    return path


def pillow_png(image: np.ndarray) -> bytes:
    return iio.imwrite("<bytes>", image, extension=".png", plugin="pillow")


def hand_loop(path: str, cameras: list[wr.Camera], out: str) -> dict:
    """Scene.load + Renderer() + render and save_outputs per view: wall seconds, and the
    seconds of each save."""
    t0 = time.perf_counter()
    scene = wr.Scene.load(path)
    saves = []
    with wr.Renderer() as r:
        for i, cam in enumerate(cameras):
            scene.lights[:] = camera_lights(cam)
            frame = r.render(scene, cam)
            t = time.perf_counter()
            frame.save_outputs(os.path.join(out, f"view_{i:03d}"))
            saves.append(time.perf_counter() - t)
    return {"seconds": time.perf_counter() - t0, "saves": saves}


def render_only(path: str, cameras: list[wr.Camera], out: str, rounds: int = 3) -> dict:
    """Median seconds for all views by separate render calls and by render_views (one warm
    renderer; the lights stay fixed, so that only the camera changes between frames), and
    the seconds of each view's ``save_outputs(previews=False)`` (render_many's default)."""
    scene = wr.Scene.load(path)
    scene.lights[:] = camera_lights(cameras[0])
    separate, views = [], []
    with wr.Renderer() as r:
        r.render(scene, cameras[0])
        for _ in range(rounds):
            t = time.perf_counter()
            for cam in cameras:
                r.render(scene, cam)
            separate.append(time.perf_counter() - t)
            t = time.perf_counter()
            for _frame in r.render_views(scene, cameras):
                pass
            views.append(time.perf_counter() - t)
        saves = []
        for i, frame in enumerate(r.render_views(scene, cameras)):
            t = time.perf_counter()
            frame.save_outputs(os.path.join(out, f"view_{i:03d}"), previews=False)
            saves.append(time.perf_counter() - t)
    return {"separate": statistics.median(separate), "views": statistics.median(views), "saves": saves}


def many(path: str, cameras: list[wr.Camera], out: str, workers: int, lp_threads: int) -> dict:
    """Wall seconds of render_many on every view."""
    jobs = [wr.Job(f"view_{i:03d}", path, cam) for i, cam in enumerate(cameras)]
    t0 = time.perf_counter()
    # (with 0 workers, the row's process was started with LP_NUM_THREADS set)
    result = wr.render_many(jobs, out, workers=workers, lp_threads=lp_threads if workers else None, progress=False)
    elapsed = time.perf_counter() - t0
    if result.failed:
        raise RuntimeError(f"render_many failed: {result.failed}")
    return {"seconds": elapsed}


def run_row(args: argparse.Namespace) -> dict:
    """One row, in this (fresh) process."""
    scene = wr.Scene.load(args.scene)
    cameras = wr.Camera.orbit(scene, args.views, width=args.size[0], height=args.size[1])
    out = tempfile.mkdtemp(prefix="wgraster-batch-bench-row-")
    try:
        kind, _, config = args.row.partition(":")
        if kind == "pillow":
            frame_module.png_bytes = pillow_png
        if kind in ("pillow", "loop"):
            return hand_loop(args.scene, cameras, out)
        if kind == "render":
            return render_only(args.scene, cameras, out)
        workers, lp = (int(x) for x in config.split("x"))
        return many(args.scene, cameras, out, workers, lp)
    finally:
        shutil.rmtree(out, ignore_errors=True)


def row(args: argparse.Namespace, path: str, name: str, lp_threads: int | None = None) -> dict:
    """Run row ``name`` in a new process (each row starts as a script would: nothing
    compiled or loaded in the process yet)."""
    env = dict(os.environ, **({"LP_NUM_THREADS": str(lp_threads)} if lp_threads else {}))
    done = subprocess.run([sys.executable, os.path.abspath(__file__), "--row", name, "--scene", path,
                           "--views", str(args.views), "--size", f"{args.size[0]}x{args.size[1]}"],
                          env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"row {name} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--views", type=int, default=24)
    p.add_argument("--size", type=parse_size, default=(512, 512))
    p.add_argument("--scene", default="sphere100k", help="sphere100k (a 100 k-triangle UV sphere) or a mesh file")
    p.add_argument("--configs", default="0x2,1x2,2x1,2x2",
                   help="render_many configurations WORKERSxLP_NUM_THREADS, comma-separated (0 workers: the "
                        "process of the row renders, with that many lavapipe threads)")
    p.add_argument("--row", help=argparse.SUPPRESS)    # the benchmark runs each row through this
    args = p.parse_args(argv)
    if args.row:
        print(json.dumps(run_row(args)))
        return 0
    configs = [tuple(int(x) for x in c.split("x")) for c in args.configs.split(",")]
    folder = tempfile.mkdtemp(prefix="wgraster-batch-bench-")
    try:
        path = scene_file(args.scene, folder)
        scene = wr.Scene.load(path)
        triangles = sum(n.mesh.num_triangles for n in scene.nodes if n.mesh is not None)
        n = args.views
        print(f"{n} views of {os.path.basename(path)} ({triangles:,} triangles) at {args.size[0]}x{args.size[1]}; "
              f"{platform.machine()}, {os.cpu_count()} cores, LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', '-')}")
        row(args, path, "render")       # compiles once: Mesa's shader cache is as warm for every row
        pillow = row(args, path, "pillow")
        loop = row(args, path, "loop")
        render = row(args, path, "render")
        rows = [("loop + Pillow PNG (Scene.load, render + save_outputs)", pillow["seconds"]),
                ("loop (Scene.load, render + save_outputs)", loop["seconds"])]
        for workers, lp in configs:
            rows.append((f"render_many {workers} x {lp}",
                         row(args, path, f"many:{workers}x{lp}", lp if workers == 0 else None)["seconds"]))
        base = rows[0][1]
        print()
        print("| what | seconds | views/s | ÷ loop + Pillow PNG |")
        print("| --- | ---: | ---: | ---: |")
        for name, seconds in rows:
            print(f"| {name} | {seconds:.2f} | {n / seconds:.1f} | {base / seconds:.2f}× |")
        print()
        render_ms = render["separate"] / n * 1e3
        save_ms = statistics.median(loop["saves"]) * 1e3
        print(f"render alone, per view: separate render calls {render_ms:.1f} ms, render_views "
              f"{render['views'] / n * 1e3:.1f} ms ({render['separate'] / render['views']:.2f}×)")
        bare_ms = statistics.median(render["saves"]) * 1e3
        print(f"save_outputs per view: {save_ms:.1f} ms ({save_ms / render_ms:.2f}× a render); with Pillow's PNG "
              f"writer {statistics.median(pillow['saves']) * 1e3:.1f} ms; without the previews (render_many's "
              f"default) {bare_ms:.1f} ms ({bare_ms / render_ms:.2f}× a render)")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
