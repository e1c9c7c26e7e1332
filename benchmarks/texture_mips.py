"""How long ``wgraster.Texture`` takes to build a trilinear texture (decoding, the mip chain
and its storage format) and how many bytes its texels take in the scene's storage binding.

    python benchmarks/texture_mips.py [--sizes N ...] [--reps R]

For each N: random N x N images, uint8 sRGB RGB (stored rgba8) and float32 linear RGB
(stored rgba32f, and as rgba16f), best of R builds; at the end the process's peak RSS. No
test asserts a time.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

import wgraster as wr


def build_seconds(image: np.ndarray, reps: int, **kw) -> tuple[float, float, wr.Texture]:
    """Best wall and CPU time (this process's, which other load on the machine disturbs
    less) of ``reps`` builds of a trilinear Texture, and the last texture."""
    wall = cpu = float("inf")
    for _ in range(reps):
        w0, c0 = time.perf_counter(), time.process_time()
        tex = wr.Texture(image, filter="trilinear", **kw)
        wall, cpu = min(wall, time.perf_counter() - w0), min(cpu, time.process_time() - c0)
    return wall, cpu, tex


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[512, 1024, 2048, 4096])
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"{os.cpu_count()} CPUs, numpy {np.__version__}; best of {args.reps}")
    print(f"{'size':>6}  {'source':<8} {'format':<8} {'wall s':>7} {'CPU s':>7} {'texels MiB':>11}")
    for n in args.sizes:
        cases = [("uint8", rng.integers(0, 256, (n, n, 3), dtype=np.uint8), {}),
                 ("float32", rng.random((n, n, 3), dtype=np.float32), {"srgb": False}),
                 ("float32", None, {"srgb": False, "format": "rgba16f"})]
        for source, image, kw in cases:
            image = cases[1][1] if image is None else image
            wall, cpu, tex = build_seconds(image, args.reps, **kw)
            print(f"{n:>5}²  {source:<8} {tex.format:<8} {wall:7.3f} {cpu:7.3f} {tex.nbytes / 2**20:11.1f}", flush=True)
            del tex
    # ru_maxrss is KiB on Linux
    print(f"peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
