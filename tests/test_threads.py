"""Threads sharing one Renderer: its calls take turns, and every frame has the bytes it has
when rendered alone. The frames run in a child process: without the lock wgpu-native aborts
the whole process ("Buffer ... is still mapped"), which would take pytest down with it."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import threading

import numpy as np
import pytest
import trimesh

import wgraster as wr

FRAMES = 50


def _jobs() -> list[tuple[wr.Scene, list[wr.Camera], tuple[str, ...]]]:
    """Two different streams of frames: other scenes, image sizes, outputs and cameras, so
    that every switch from one to the other reallocates buffers and rebuilds bind groups."""
    spheres = wr.Scene()
    spheres.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2)))
    spheres.add(wr.Mesh.from_trimesh(trimesh.creation.box((4, 0.1, 4))), transform=wr.translate(0, -1.2, 0))
    spheres.add(wr.DirectionalLight(direction=(-0.4, -1, -0.3), shadow=wr.Shadow(resolution=64)))
    boxes = wr.Scene(background=(0.1, 0.2, 0.3, 1.0))
    box = wr.Mesh.from_trimesh(trimesh.creation.box((1, 1, 1)))
    for x in (-1.0, 0.5):
        boxes.add(box, wr.Material(color=(0.9, 0.4, 0.2), shading="flat"), transform=wr.translate(x, 0, x))
    boxes.add(wr.PointLight(position=(2, 3, 2), intensity=6.0))
    angles = 2 * np.pi * np.arange(FRAMES) / FRAMES
    orbit = [wr.Camera.look_at((3 * np.sin(a), 1.0, 3 * np.cos(a)), width=64, height=48) for a in angles]
    rise = [wr.Camera.look_at((0.5, 0.5 + 3 * a / np.pi, 4.0), width=48, height=64) for a in angles]
    return [(spheres, orbit, ("color", "depth")),
            (boxes, rise, ("color", "normal", "triangle_id", "instance_id"))]


def _frame_record(frame: wr.Frame, outputs: tuple[str, ...]) -> tuple[str, int]:
    """The sha256 of the frame's outputs and its number of covered pixels."""
    digest = hashlib.sha256()
    for name in outputs:
        digest.update(np.ascontiguousarray(getattr(frame, name)).tobytes())
    covered = np.isfinite(frame.depth) if frame.depth is not None else frame.triangle_id >= 0
    return digest.hexdigest(), int(covered.sum())


def _child() -> None:
    """Print, as one JSON line, every frame's record rendered one job after the other and
    rendered by two threads at once through the same renderer."""
    jobs = _jobs()
    with wr.Renderer() as renderer:
        sequential = [[_frame_record(renderer.render(scene, cam, outputs), outputs) for cam in cams]
                      for scene, cams, outputs in jobs]
        threaded: list[list] = [[], []]
        errors: list[BaseException] = []
        start = threading.Barrier(len(jobs))

        def run(i: int) -> None:
            scene, cams, outputs = jobs[i]
            start.wait()
            try:
                threaded[i] = [_frame_record(renderer.render(scene, cam, outputs), outputs) for cam in cams]
            except BaseException as exc:  # reported to the parent, which fails the test
                errors.append(exc)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(len(jobs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    print(json.dumps({"sequential": sequential, "threaded": threaded, "errors": [repr(e) for e in errors]}))


@pytest.mark.slow
def test_two_threads_sharing_a_renderer_give_the_sequential_bytes() -> None:
    proc = subprocess.run([sys.executable, __file__], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"child exited with {proc.returncode}:\n{proc.stderr[-3000:]}"
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["errors"] == []
    sequential, threaded = result["sequential"], result["threaded"]
    for job in sequential:
        assert len(job) == FRAMES and len({digest for digest, _ in job}) == FRAMES  # every camera differs
        assert min(covered for _, covered in job) > 100
    assert threaded == sequential


if __name__ == "__main__":
    _child()
