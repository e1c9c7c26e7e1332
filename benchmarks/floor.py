"""How much of the render pipeline's frame the unavoidable passes alone take.

For each scene and size: the lean render pipeline's frame (``baseline.py``), wgraster's frame, and three
of wgraster's costs measured without ``profile=True``'s per-pass waits: ``setup`` and
``shade`` as differences of prefixes of the frame's own command buffer (the steps up to and
including the pass, minus the steps before it, each submitted whole and waited for once),
and the readback of colour, depth and triangle ids alone (the GPU idle). ``shade`` + readback is what
any deferred design pays for the covered pixels' shading and the outputs; on dense meshes
``setup`` (every triangle fetched, snapped and written) joins it. Their ratios to the
render pipeline's frame bound what the rest of the frame could ever win.

    python benchmarks/floor.py [--scenes NAME ...] [--sizes WxH ...] [--reps N]

Records the renderer's plan (``Renderer.execute``) and measures; no test asserts a time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from wgraster import Renderer
from wgraster.cli import parse_size
from wgraster.plan import Dispatch, Step

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))     # the other benchmark scripts
from baseline import RenderPipelineBaseline, baseline_device  # noqa: E402
from bench import OUTPUTS, machine_line, markdown_table  # noqa: E402
from scenes import SCENES, framing_camera  # noqa: E402


class _Recorder:
    """Keeps the steps and reads of every frame the renderer executes (``execute`` is the
    renderer's own, unwrapped)."""

    def __init__(self, renderer: Renderer):
        self.steps: list[Step] = []
        self.reads: list[str] = []
        self.execute = renderer.execute

        def wrapped(steps: list[Step], reads: list[str], profile: bool):
            self.steps, self.reads = steps, reads
            return self.execute(steps, reads, profile)

        renderer.execute = wrapped


def _submit(renderer: Renderer, steps: list[Step]) -> float:
    """Record ``steps`` into one command buffer, submit it, wait; ms."""
    commands = renderer.executor.encode(steps)
    renderer.executor.wait()                               # idle first
    t0 = time.perf_counter()
    renderer.device.queue.submit([commands])
    renderer.executor.wait()
    return (time.perf_counter() - t0) * 1e3


def _pass_ms(renderer: Renderer, steps: list[Step], name: str) -> float:
    """What the dispatches of pass ``name`` add to the frame's command buffer: per run of
    consecutive steps that are its dispatches (one per chunk and phase for setup, the four
    lists for shade), the prefix through the run minus the prefix before it."""
    mine = [k for k, s in enumerate(steps) if isinstance(s, Dispatch) and s.timing_name == name]
    runs = []
    for k in mine:
        if runs and k == runs[-1][1] + 1:
            runs[-1][1] = k
        else:
            runs.append([k, k])
    return sum(_submit(renderer, steps[:last + 1]) - _submit(renderer, steps[:first]) for first, last in runs)


def measure(renderer: Renderer, recorder: _Recorder, baseline: RenderPipelineBaseline, name: str,
            size: tuple[int, int], reps: int) -> dict[str, float]:
    """Medians (ms) over ``reps`` interleaved repetitions: ``rp`` and ``frame`` (both
    renderers' frames), ``setup``, ``shade``, ``readback``."""
    scene = SCENES[name]()
    camera = framing_camera(scene, *size)
    baseline.load(scene)
    try:
        baseline.render(scene, camera)
        for _ in range(2):      # warm-up; the second frame is the steady state's plan
            renderer.render(scene, camera, outputs=OUTPUTS)
        steps = recorder.steps
        reads = [r for r in recorder.reads if r.startswith("out_")]
        t: dict[str, list[float]] = {k: [] for k in ("setup", "shade", "readback", "frame", "rp")}
        for _ in range(reps):
            t["setup"].append(_pass_ms(renderer, steps, "setup"))
            t["shade"].append(_pass_ms(renderer, steps, "shade"))
            t0 = time.perf_counter()
            recorder.execute([], reads, False)          # no steps: the reads alone
            t["readback"].append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            renderer.render(scene, camera, outputs=OUTPUTS)
            t["frame"].append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            baseline.render(scene, camera)
            t["rp"].append((time.perf_counter() - t0) * 1e3)
    finally:
        baseline.release()
    return {k: statistics.median(v) for k, v in t.items()}


def row(name: str, size: tuple[int, int], m: dict[str, float]) -> list[str]:
    """The table row of ``measure``'s medians, with their ratios to the render pipeline's frame."""
    floor = m["shade"] + m["readback"]
    ms = [f"{m[k]:.2f}" for k in ("rp", "frame")] + [f"{m['frame'] / m['rp']:.2f}"]
    ms += [f"{m[k]:.2f}" for k in ("setup", "shade", "readback")]
    return [name, f"{size[0]}x{size[1]}", *ms, f"{floor / m['rp']:.2f}", f"{(floor + m['setup']) / m['rp']:.2f}"]


HEADER = ["scene", "size", "lean RP ms", "wgraster ms", "ratio", "setup ms", "shade ms",
          "readback ms", "shade + readback, ratio", "+ setup, ratio"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", choices=list(SCENES), metavar="NAME",
                    default=["ico4", "ico6", "ico7", "ico8", "grid8x8"])
    ap.add_argument("--sizes", nargs="+", type=parse_size, metavar="WxH", default=[(512, 512), (1920, 1080)])
    ap.add_argument("--reps", type=int, default=9, help="interleaved repetitions (default 9)")
    args = ap.parse_args(argv)
    if args.reps < 1:
        ap.error("--reps must be at least 1")
    with Renderer() as renderer:
        recorder = _Recorder(renderer)
        baseline = RenderPipelineBaseline(baseline_device(renderer.device.adapter))
        print(machine_line(renderer) + "\n")
        rows = [row(name, size, measure(renderer, recorder, baseline, name, size, args.reps))
                for size in args.sizes for name in args.scenes]
    print(markdown_table(HEADER, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
