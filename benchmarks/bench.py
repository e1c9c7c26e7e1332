"""Benchmark: wgraster's compute pipeline against a lean wgpu render pipeline.

Both draw the same scene on the same adapter in the same run: the render pipeline
(``baseline.py`` here, "lean RP") is what a speed-minded wgpu user would write for the same
image (vertex attributes, constants in small uniforms, the Phong terms of the scene's lights
inline in a generated fragment shader, sRGB by the target format, hardware depth test and
shadow-map comparisons); the scenes are ``scenes.py``'s, each also with every material
double-sided (``-ds`` rows). Each frame of either renderer includes the readback of colour,
depth and triangle ids into numpy arrays. Warm-up frames are excluded; the frames of the two
renderers are interleaved so that load from other processes hits both alike.
``--samples 4 ...`` adds anti-aliased frames to the same interleaving: wgraster's
``render(..., samples=N)`` and the lean RP with N x MSAA, in a table of their own.

Transparency: ``--scenes glass64`` (not among the defaults) is 64 transparent layers over an
opaque floor (``scenes.glass_scene``); wgraster composites every pixel's fragments sorted by
depth (exact), the lean RP draws them blended after sorting whole triangles back to front
every frame (exact here only because no two layers meet within the view); ``glass6`` is the
same with 6 layers. The colour-diff columns hold the two composites against each other.

    python benchmarks/bench.py [--quick] [--scenes NAME ...] [--sizes WxH ...] [...]
    python benchmarks/bench.py --scenes glass64 --sizes 1920x1080 --sides single

(or ``./run.sh bench [ARGS]``); ``--help`` lists the options.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import wgpu

from wgraster.cli import parse_size
from wgraster.executor import HOST_TIMINGS
from wgraster.plan import SHADOW_LABEL
from wgraster.renderer import Renderer
from wgraster.samples import SAMPLE_COUNTS
from wgraster.scene import Scene

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))     # the other benchmark scripts
from baseline import RenderPipelineBaseline, baseline_device  # noqa: E402
from scenes import (  # noqa: E402
    OPT_IN,
    SCAN_PACKAGE,
    SCENES,
    double_sided,
    framing_camera,
    icosphere_scene,
    num_triangles,
    scan_path,
    shadow_scene,
)

Size = tuple[int, int]
DEFAULT_SIZES: list[Size] = [(512, 512), (1920, 1080)]
QUICK_SIZES: list[Size] = [(256, 256)]
QUICK_SCENES = ["ico2", "ico4", "overdraw"]
DEFAULT_SCENES = [n for n in SCENES if n not in OPT_IN]      # the glass scenes when named only
SWEEP_SUBDIVISIONS = (2, 4, 5, 6, 7, 8)
SWEEP_SIZES: list[Size] = [(256, 256), (512, 512), (1024, 1024), (1920, 1080)]
OUTPUTS = ("color", "depth", "triangle_id", "instance_id")    # wgraster's; the two ids are one buffer
SIDES = {"single": (False,), "double": (True,), "both": (False, True)}
DOUBLE_SIDED = "-ds"    # the row-name suffix of a scene with every material double-sided
LEGEND = ("ratio = wgraster / lean RP; Mtri/s and Mpix/s are wgraster's; mask diff = pixels "
          "covered by exactly one renderer; colour diff = mean |RGB difference| (0..255) where both "
          f"cover; id diff = pixels both cover with different triangles; NAME{DOUBLE_SIDED}: every "
          "material double-sided (no culling in either renderer; none for scenes that are so already).")
SAMPLES_LEGEND = ("N× = N samples per pixel: wgraster's render(..., samples=N), and the lean RP's main pass "
                  "with N× MSAA (multisampled colour resolved by the pass, multisampled depth32float and "
                  "r32sint ids, then one full-screen pass that copies sample 0 of depth and ids into "
                  "single-sample targets, so both read back colour, depth and ids as in the 1× frames; "
                  "shadow maps single-sample); N× ÷ 1× = wgraster against its own 1-sample frame of the same "
                  "run; n/a: the device takes no N-sample targets for the lean RP (lavapipe: 1 and 4 only); "
                  "N× colour diff = mean |RGB difference| (0..255) of the two N× images over every pixel.")


# -- measuring ---------------------------------------------------------------------------------


def rss_bytes() -> int | None:
    """Resident set size of this process (VmRSS of /proc/self/status), None off Linux."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


@dataclass
class Row:
    """One (scene, size) measurement."""

    scene: str
    size: Size
    triangles: int
    wg_ms: float
    rp_ms: float
    passes: dict[str, float]        # median ms per entry of Frame.timings
    coverage: float                 # fraction of pixels wgraster hit
    mask_diff: float                # fraction of pixels hit by exactly one renderer
    color_diff: float               # mean |RGB difference| (0..255) where both hit
    id_diff: float                  # fraction of the pixels both hit that show different triangles
    gpu_bytes: int                  # Renderer.gpu_bytes after the frames
    rss: list[int] = field(default_factory=list)  # RSS after each wgraster frame
    wg_samples: dict[int, float] = field(default_factory=dict)        # N > 1: median ms of samples=N
    rp_samples: dict[int, float | None] = field(default_factory=dict)  # N x MSAA (None: not on the device)
    samples_diff: dict[int, float | None] = field(default_factory=dict)  # mean |RGB diff| of the N x images

    @property
    def ratio(self) -> float:
        return self.wg_ms / self.rp_ms


TRANSFORM_AFTER_CHANGE = "transform (scene changed)"    # per-pass column: not in the timed frames


def measure(renderer: Renderer, baseline: RenderPipelineBaseline, name: str, scene: Scene,
            size: Size, frames: int, warmup: int, samples: tuple[int, ...] = ()) -> Row:
    """Median frame times of both renderers on one scene (loaded into ``baseline``) and size,
    and their agreement; for each N of ``samples`` (each > 1) also wgraster's frame with
    ``samples=N`` and the baseline's with N x MSAA (where the device takes N samples),
    interleaved with the others frame by frame."""
    camera = framing_camera(scene, *size)
    wg_times, rp_times, rss = [], [], []
    timings: list[dict[str, float]] = []
    msaa = [n for n in samples if n in baseline.supported_samples()]
    wg_n: dict[int, list[float]] = {n: [] for n in samples}
    rp_n: dict[int, list[float]] = {n: [] for n in msaa}
    last: dict[int, tuple] = {}
    for i in range(warmup + frames):
        t0 = time.perf_counter()
        frame = renderer.render(scene, camera, outputs=OUTPUTS)
        t1 = time.perf_counter()
        images = baseline.render(scene, camera)
        t2 = time.perf_counter()
        if i >= warmup:
            wg_times.append((t1 - t0) * 1e3)
            rp_times.append((t2 - t1) * 1e3)
            timings.append(frame.timings)
            rss.append(rss_bytes() or 0)
        for n in samples:       # the same method: render + readback of the same outputs
            t0 = time.perf_counter()
            aa = renderer.render(scene, camera, outputs=OUTPUTS, samples=n)
            t1 = time.perf_counter()
            aa_images = baseline.render(scene, camera, samples=n) if n in rp_n else None
            t2 = time.perf_counter()
            if i >= warmup:
                wg_n[n].append((t1 - t0) * 1e3)
                if n in rp_n:
                    rp_n[n].append((t2 - t1) * 1e3)
            last[n] = aa, aa_images
    hit_wg = np.isfinite(frame.depth)
    hit_rp = images.depth < 1.0
    both = hit_wg & hit_rp
    diff = np.abs(frame.color[..., :3].astype(np.int16) - images.color[..., :3].astype(np.int16))
    triangle, node = baseline.split_ids(images.ids)
    other = both & ((triangle != frame.triangle_id) | (node != frame.instance_id))
    if renderer.info.adapter_type == "CPU":
        # timestamps do not bracket the work on lavapipe: one extra frame with every pass
        # submitted and waited for on its own gives the breakdown
        timings = [renderer.render(scene, camera, outputs=OUTPUTS, profile=True).timings]
    names = dict.fromkeys(name for t in timings for name in t)
    passes = {k: statistics.median(float(t.get(k, 0.0)) for t in timings) for k in names}
    # the frames above move nothing, so they skip transform; what it costs when a node moves
    renderer.invalidate()
    moved = renderer.render(scene, camera, outputs=OUTPUTS, profile=True).timings
    passes[TRANSFORM_AFTER_CHANGE] = moved.get("transform", 0.0)
    samples_diff = {n: None if im is None else
                    float(np.abs(aa.color[..., :3].astype(np.int16) - im.color[..., :3].astype(np.int16)).mean())
                    for n, (aa, im) in last.items()}
    return Row(name, size, num_triangles(scene), statistics.median(wg_times),
               statistics.median(rp_times), passes, float(hit_wg.mean()), float(np.mean(hit_wg != hit_rp)),
               float(diff[both].mean()) if both.any() else 0.0,
               float(other.sum() / both.sum()) if both.any() else 0.0, renderer.gpu_bytes, rss,
               {n: statistics.median(t) for n, t in wg_n.items()},
               {n: statistics.median(rp_n[n]) if n in rp_n else None for n in samples}, samples_diff)


def shadow_cost_table(renderer: Renderer, sizes: list[Size], frames: int, warmup: int) -> str:
    """What the shadow maps cost wgraster: the same scene with and without them (the main
    table's ``shadows`` rows hold the scene with its maps against the lean RP's)."""
    body = []
    for size in sizes:
        ms = {}
        for shadows in (False, True):
            scene = shadow_scene(shadows)
            camera = framing_camera(scene, *size)
            times = []
            for i in range(warmup + frames):
                t0 = time.perf_counter()
                renderer.render(scene, camera, outputs=OUTPUTS)
                if i >= warmup:
                    times.append((time.perf_counter() - t0) * 1e3)
            ms[shadows] = statistics.median(times)
            if shadows:
                prof = renderer.render(scene, camera, outputs=OUTPUTS, profile=True).timings
                shadow_ms = sum(v for k, v in prof.items() if k.startswith(SHADOW_LABEL))
        body.append([_size(size), f"{ms[False]:.1f}", f"{ms[True]:.1f}", f"{ms[True] - ms[False]:.1f}",
                     f"{ms[True] / ms[False]:.2f}", f"{shadow_ms:.1f}"])
    return markdown_table(["size", "no shadows ms", "2 shadow maps ms", "cost ms", "ratio",
                           "shadow passes ms (profiled)"], body)


def variants(name: str, build: Callable[[], Scene], sides: tuple[bool, ...]):
    """(row name, scene) of each of ``sides`` (False: as built, True: every material
    double-sided), leaving out a double-sided copy of a scene that is double-sided already."""
    for ds in sides:
        scene = build()
        if not ds:
            yield name, scene
        elif not all(n.material.double_sided for n in scene.nodes if n.mesh is not None):
            yield name + DOUBLE_SIDED, double_sided(scene)


def run_rows(renderer: Renderer, baseline: RenderPipelineBaseline, scenes: dict[str, Callable[[], Scene]],
             sizes: list[Size], frames: int, warmup: int, sides: tuple[bool, ...] = (False,),
             samples: tuple[int, ...] = ()) -> list[Row]:
    """Measure every scene (in each of ``sides``) at every size with one wgraster renderer
    and one baseline (and, for each N of ``samples``, both anti-aliased with N samples)."""
    rows = []
    for base, build in scenes.items():
        for name, scene in variants(base, build, sides):
            baseline.load(scene)
            for size in sizes:
                row = measure(renderer, baseline, name, scene, size, frames, warmup, samples)
                aa = "".join(f"; {n}x: wgraster {row.wg_samples[n]:.1f} ms, lean RP "
                             + ("n/a" if row.rp_samples[n] is None else f"{row.rp_samples[n]:.1f} ms")
                             for n in samples)
                print(f"  {name} {size[0]}x{size[1]}: wgraster {row.wg_ms:.1f} ms, "
                      f"lean RP {row.rp_ms:.1f} ms{aa}", file=sys.stderr, flush=True)
                rows.append(row)
            baseline.release()
    return rows


# -- reports -----------------------------------------------------------------------------------


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _size(s: Size) -> str:
    return f"{s[0]}x{s[1]}"


def results_table(rows: list[Row]) -> str:
    """The main table: frame times, ratio, throughput and agreement."""
    return markdown_table(
        ["scene", "size", "triangles", "wgraster ms", "lean RP ms", "ratio", "Mtri/s",
         "Mpix/s", "coverage %", "mask diff %", "colour diff", "id diff %"],
        [[r.scene, _size(r.size), f"{r.triangles:,}", f"{r.wg_ms:.1f}", f"{r.rp_ms:.1f}",
          f"{r.ratio:.2f}", f"{r.triangles / r.wg_ms / 1e3:.2f}",
          f"{r.size[0] * r.size[1] / r.wg_ms / 1e3:.1f}", f"{100 * r.coverage:.1f}",
          f"{100 * r.mask_diff:.3f}",
          f"{r.color_diff:.2f}", f"{100 * r.id_diff:.3f}"] for r in rows])


def samples_table(rows: list[Row], samples: tuple[int, ...]) -> str:
    """The anti-aliasing table: the 1-sample frame times, then for each N of ``samples``
    wgraster's samples=N frame, its ratio to wgraster's 1-sample frame, the lean RP's N x MSAA
    frame, wgraster N x over lean RP N x, and how far apart the two N x images are."""
    header = ["scene", "size", "triangles", "wgraster 1× ms", "lean RP 1× ms"]
    for n in samples:
        header += [f"wgraster {n}× ms", f"wgraster {n}× ÷ 1×", f"lean RP {n}× MSAA ms",
                   f"wgraster {n}× ÷ lean RP {n}×", f"{n}× colour diff"]
    body = []
    for r in rows:
        cells = [r.scene, _size(r.size), f"{r.triangles:,}", f"{r.wg_ms:.1f}", f"{r.rp_ms:.1f}"]
        for n in samples:
            wg, rp, diff = r.wg_samples[n], r.rp_samples[n], r.samples_diff[n]
            cells += [f"{wg:.1f}", f"{wg / r.wg_ms:.2f}", "n/a" if rp is None else f"{rp:.1f}",
                      "n/a" if rp is None else f"{wg / rp:.2f}", "n/a" if diff is None else f"{diff:.2f}"]
        body.append(cells)
    return markdown_table(header, body)


SHADOW_PASSES = "shadow maps"     # per-pass column: every pass of every shadow view, summed


def passes_table(rows: list[Row]) -> str:
    """Per-pass medians of ``Frame.timings`` (ms) for every row (the shadow views' passes in
    one column), and the sum of the GPU passes (every entry but the host-side
    ``HOST_TIMINGS`` and the scene-change transform, which the timed frames skip) to hold
    against the host's wait."""
    shadows = any(k.startswith(SHADOW_LABEL) for r in rows for k in r.passes)

    def cells(r: Row) -> dict[str, float]:
        out = {SHADOW_PASSES: 0.0} if shadows else {}
        for k, v in r.passes.items():
            key = SHADOW_PASSES if k.startswith(SHADOW_LABEL) else k
            out[key] = out.get(key, 0.0) + v
        return out
    table = [cells(r) for r in rows]
    keys = list(dict.fromkeys(k for t in table for k in t))
    gpu = [k for k in keys if k not in HOST_TIMINGS and k != TRANSFORM_AFTER_CHANGE]
    return markdown_table(
        ["scene", "size"] + keys + ["sum of passes"],
        [[r.scene, _size(r.size)] + [f"{t.get(k, 0.0):.2f}" for k in keys]
         + [f"{sum(t.get(k, 0.0) for k in gpu):.2f}"] for r, t in zip(rows, table, strict=True)])


def memory_table(rows: list[Row]) -> str:
    """Peak ``Renderer.gpu_bytes`` and process RSS over each scene's rows."""
    out = []
    for name in dict.fromkeys(r.scene for r in rows):
        mine = [r for r in rows if r.scene == name]
        rss = [x for r in mine for x in r.rss]
        out.append([name, f"{mine[0].triangles:,}", f"{max(r.gpu_bytes for r in mine) / 2**20:.1f}",
                    f"{max(rss) / 2**20:.0f}" if rss and max(rss) else "n/a"])
    return markdown_table(["scene", "triangles", "peak wgraster GPU MiB", "peak RSS MiB"], out)


def machine_line(renderer: Renderer) -> str:
    """Adapter, driver and host in one line."""
    i = renderer.info
    return (f"device: {i.name} ({i.adapter_type}, {i.backend}, {i.driver}); "
            f"visibility: {i.visibility_path}; wgpu-py {wgpu.__version__}; "
            f"{os.cpu_count()} CPUs, LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}; "
            f"Python {platform.python_version()} on {platform.machine()}")


def plot_sweep(rows: list[Row], path: str) -> bool:
    """Frame time against triangles per size, both renderers; False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, size in enumerate(dict.fromkeys(r.size for r in rows)):
        mine = [r for r in rows if r.size == size]
        tris = [r.triangles for r in mine]
        ax.plot(tris, [r.wg_ms for r in mine], "o-", color=f"C{k}", label=f"wgraster {_size(size)}")
        ax.plot(tris, [r.rp_ms for r in mine], "s--", color=f"C{k}",
                label=f"lean RP {_size(size)}")
    ax.set(xscale="log", yscale="log", xlabel="triangles", ylabel="median frame ms",
           title="icosphere sweep")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return True


def cold_start(runs: int = 3) -> str:
    """Seconds from starting ``python -m wgraster render -o tmp.png`` to the image on disk."""
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs):
            out = os.path.join(tmp, f"cold{k}.png")
            cmd = [sys.executable, "-m", "wgraster", "render", "-o", out]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
            dt = time.perf_counter() - t0
            if proc.returncode != 0 or not os.path.isfile(out):
                tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
                return (f"cold start: `{' '.join(cmd[1:])}` failed (exit {proc.returncode}): "
                        + " / ".join(tail))
            times.append(dt)
    return (f"cold start (`python -m wgraster render -o tmp.png`, process start to image on disk): "
            f"median {statistics.median(times):.2f} s over {runs} runs "
            f"({', '.join(f'{t:.2f}' for t in times)})")


# -- command line ------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The benchmark's arguments."""
    p = argparse.ArgumentParser(prog="benchmarks/bench.py", description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", type=parse_size, metavar="WxH",
                   help="image sizes (default 512x512 1920x1080)")
    p.add_argument("--scenes", nargs="+", choices=list(SCENES), metavar="NAME",
                   help=f"subset of scenes: {', '.join(SCENES)} (default all but {', '.join(OPT_IN)}; "
                   f"scan if {SCAN_PACKAGE} is installed)")
    p.add_argument("--sides", choices=list(SIDES),
                   help=f"single-sided materials as the scenes have them, every material double-sided "
                   f"(rows NAME{DOUBLE_SIDED}), or both (default both; single with --quick)")
    p.add_argument("--frames", type=int, help="measured frames per row (default 5)")
    p.add_argument("--warmup", type=int, help="warm-up frames per row, not measured (default 2)")
    p.add_argument("--quick", action="store_true",
                   help=f"CI smoke: scenes {' '.join(QUICK_SCENES)} at 256x256, 2 frames, 1 warm-up")
    p.add_argument("--no-table", action="store_true", help="skip the main scene table")
    p.add_argument("--sweep", action="store_true",
                   help=f"sweep icosphere subdivisions ({', '.join(map(str, SWEEP_SUBDIVISIONS))}; the "
                   "first three with --quick) and resolutions (--sizes, else 256x256 to 1920x1080); "
                   "PNG plot if matplotlib is installed")
    p.add_argument("--plot", default="bench_sweep.png", help="where --sweep writes its plot")
    p.add_argument("--cold-start", action="store_true",
                   help="time `python -m wgraster render` from process start to image written")
    p.add_argument("--memory", action="store_true",
                   help="peak Renderer.gpu_bytes and process RSS per scene")
    p.add_argument("--shadows", action="store_true",
                   help="cost of two (default 1024^2) shadow maps on a sphere-and-floor scene")
    p.add_argument("--samples", nargs="+", type=int, choices=SAMPLE_COUNTS, default=[1], metavar="N",
                   help="samples per pixel (1, 4, 8, 16): each N > 1 adds frames of wgraster's "
                   "render(samples=N) and of the lean RP with N x MSAA to every row's interleaving, "
                   "reported in a table of their own (default 1: none)")
    p.add_argument("--device", help="adapter for Renderer(device=...): cpu, gpu or a name substring")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; prints markdown tables to stdout, progress to stderr."""
    args = build_parser().parse_args(argv)
    frames = args.frames if args.frames is not None else (2 if args.quick else 5)
    warmup = args.warmup if args.warmup is not None else (1 if args.quick else 2)
    sizes = args.sizes or (QUICK_SIZES if args.quick else DEFAULT_SIZES)
    names = args.scenes or (QUICK_SCENES if args.quick else DEFAULT_SCENES)
    sides = SIDES[args.sides or ("single" if args.quick else "both")]
    if frames < 1 or warmup < 0:
        print("benchmarks/bench.py: need --frames >= 1 and --warmup >= 0", file=sys.stderr)
        return 2
    skipped = ""
    if "scan" in names and scan_path() is None:
        if args.scenes:
            print(f"benchmarks/bench.py: the scan scene needs its mesh: pip install {SCAN_PACKAGE}", file=sys.stderr)
            return 2
        names = [n for n in names if n != "scan"]
        skipped = f" (no scan row: pip install {SCAN_PACKAGE} ships its mesh)"
    renderer = Renderer(args.device)
    baseline = RenderPipelineBaseline(baseline_device(renderer.device.adapter))
    print(machine_line(renderer))
    samples = tuple(sorted({n for n in args.samples if n > 1}))
    aa = f"; also with {', '.join(map(str, samples))} samples per pixel" if samples else ""
    print(f"frames: median of {frames} after {warmup} warm-up; each frame = render + readback of "
          f"colour, depth and triangle ids{skipped}{aa}\n")
    if not args.no_table:
        rows = run_rows(renderer, baseline, {n: SCENES[n] for n in names}, sizes, frames, warmup, sides,
                        samples)
        print(results_table(rows))
        print(f"\n{LEGEND}")
        if samples:
            print("\nAnti-aliasing (the same frames' 1× times):\n")
            print(samples_table(rows, samples))
            print(f"\n{SAMPLES_LEGEND}")
        print("\nPer-pass medians from Frame.timings (ms; GPU timestamps where available):\n")
        print(passes_table(rows))
        if args.memory:
            print("\nMemory (RSS includes the lean RP's resources):\n")
            print(memory_table(rows))
    if args.shadows:
        print("\nCost of shadows (3 spheres + floor, directional + spot light, default 1024^2 maps):\n")
        print(shadow_cost_table(renderer, sizes, frames, warmup))
    if args.sweep:
        subdivisions = SWEEP_SUBDIVISIONS[:3] if args.quick else SWEEP_SUBDIVISIONS
        sweep = {f"ico{s}": (lambda s=s: icosphere_scene(s)) for s in subdivisions}
        rows = run_rows(renderer, baseline, sweep, args.sizes or SWEEP_SIZES, frames, warmup,
                        samples=samples)
        print("\nSweep over icosphere subdivisions and resolutions:\n")
        print(results_table(rows))
        print(f"\n{LEGEND}")
        if samples:
            print("\nAnti-aliasing in the sweep:\n")
            print(samples_table(rows, samples))
            print(f"\n{SAMPLES_LEGEND}")
        if plot_sweep(rows, args.plot):
            print(f"\nplot written to {args.plot}")
        else:
            print("\n(matplotlib not importable: no plot)")
    if args.cold_start:
        print("\n" + cold_start())
    renderer.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
