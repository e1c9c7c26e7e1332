"""What memory accesses and branches cost in a compute shader on this adapter.

The design choices of wgraster's passes on lavapipe (lists and indirect dispatches instead of
early-outs, uniform loops over tile lists, few per-pixel loads) rest on these numbers. Each
row is one small kernel over 2^21 invocations (workgroups of 64), timed as the best of 6
submissions of 4 dispatches; ns per invocation.

    python benchmarks/lavapipe_costs.py [--device cpu|gpu|NAME] [--invocations N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import wgpu

from wgraster.device import select_adapter

N = 1 << 21          # invocations per dispatch (default)
M = 1 << 20          # entries of the big table (16 MiB of vec4f: beyond the caches)

HEADER = """
@group(0) @binding(0) var<storage, read> idx: array<u32>;
@group(0) @binding(1) var<storage, read> tab: array<vec4f>;
@group(0) @binding(2) var<storage, read_write> outp: array<vec4f>;
"""

STEP = "s = inverseSqrt(s * s + 1.0) * s + 0.25; "
ALU = STEP * 32                                           # straight-line code
ALU_LOOP = "for (var k = 0u; k < 32u; k++) { " + STEP + "}"  # the same as a loop
# name -> kernel body; g is the invocation index, i a random index per invocation
KERNELS = {
    "one vec4 store (baseline)": "outp[g] = vec4f(f32(g));",
    "+ vec4 load, index = invocation": "outp[g] = tab[g & 1048575u];",
    "+ vec4 load, random index, cached table (64 KiB)": "outp[g] = tab[i & 4095u];",
    "+ 3 vec4 loads, random index, cached table":
        "let j = i & 4095u; outp[g] = tab[j] + tab[j + 1u] + tab[j + 2u];",
    "+ vec4 load, random index, 16 MiB table": "outp[g] = tab[i];",
    "+ 16 vec4 loads in a loop, uniform index":
        "var s = vec4f(0.0); for (var k = 0u; k < n; k++) { s += tab[k]; } outp[g] = s;",
    "+ 16 vec4 loads in a loop, per-lane index":
        "var s = vec4f(0.0); for (var k = 0u; k < n; k++) { s += tab[(k + i) & 4095u]; } outp[g] = s;",
    "+ 32 x (vec4 inverseSqrt, 2 FMAs)": f"var s = vec4f(f32(g)); {ALU} outp[g] = s;",
    "+ the same behind a branch no lane takes":
        f"var s = vec4f(f32(g)); if (i == 0xffffffffu) {{ {ALU} }} outp[g] = s;",
    "+ the same behind a uniform branch (a value every lane shares) not taken":
        f"var s = vec4f(f32(g)); if (idx[0] == 0xffffffffu) {{ {ALU} }} outp[g] = s;",
    "+ the same as a loop behind a branch no lane takes":
        f"var s = vec4f(f32(g)); if (i == 0xffffffffu) {{ {ALU_LOOP} }} outp[g] = s;",
    "+ the straight-line code in a loop of 0 trips (1 where taken), no lane takes it":
        f"var s = vec4f(f32(g)); for (var k = 0u; k < select(0u, 1u, i == 0xffffffffu); k++) {{ {ALU} }} outp[g] = s;",
    "+ 3 vec4 loads behind a branch no lane takes":
        "var s = vec4f(f32(g)); if (i == 0xffffffffu) { let j = i & 4095u; s = tab[j] + tab[j + 1u] + tab[j + 2u]; }"
        " outp[g] = s;",
}
PROLOGUE = "_ = &tab; let g = gid.x + gid.y * 65535u * 64u; let i = idx[g]; let n = idx[0] % 1u + 16u;\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--device", default=None, help="cpu, gpu or a substring of the adapter name")
    ap.add_argument("--invocations", type=int, default=N,
                    help=f"invocations per dispatch, a multiple of 64 up to {N} (default)")
    args = ap.parse_args(argv)
    n = args.invocations
    if not (64 <= n <= N and n % 64 == 0):
        ap.error(f"--invocations must be a multiple of 64 in 64..{N}")
    adapter = select_adapter(args.device)
    dev = adapter.request_device_sync()
    rng = np.random.default_rng(0)
    storage = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC
    b_idx = dev.create_buffer_with_data(data=rng.integers(0, M, n).astype(np.uint32), usage=storage)
    b_tab = dev.create_buffer_with_data(data=rng.random((M, 4), dtype=np.float32), usage=storage)
    b_out = dev.create_buffer(size=n * 16, usage=storage)
    info = adapter.info
    print(f"adapter: {info.get('device', '?')} ({info.get('adapter_type', '?')}, {info.get('backend_type', '?')})")
    print("\n| kernel | ns / invocation | minus baseline |\n| --- | --- | --- |")
    base = None
    for name, body in KERNELS.items():
        code = HEADER + ("@compute @workgroup_size(64)\nfn main(@builtin(global_invocation_id) gid: vec3u) {\n"
                         + PROLOGUE + body + "\n}\n")
        pipe = dev.create_compute_pipeline(layout="auto", compute={
            "module": dev.create_shader_module(code=code), "entry_point": "main"})
        group = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[
            {"binding": k, "resource": {"buffer": b}} for k, b in enumerate((b_idx, b_tab, b_out))])
        best = float("inf")
        for _ in range(6):
            enc = dev.create_command_encoder()
            for _ in range(4):
                cp = enc.begin_compute_pass()
                cp.set_pipeline(pipe)
                cp.set_bind_group(0, group)
                cp.dispatch_workgroups(n // 64)
                cp.end()
            t0 = time.perf_counter()
            dev.queue.submit([enc.finish()])
            dev.queue.read_buffer(b_out, 0, 16)     # waits for the work
            best = min(best, (time.perf_counter() - t0) / 4)
        ns = best * 1e9 / n
        base = ns if base is None else base
        print(f"| {name} | {ns:.2f} | {ns - base:+.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
