"""The frame plan: the ordered list of buffer clears and compute dispatches of one frame.

The plan only names passes, buffers and sizes; ``renderer.py`` executes it. Reading this
file top to bottom is reading the pipeline:

    transform -> per chunk of triangles: [clear bins, setup (+ small-triangle raster),
    bin_scan, bin_scatter, raster_tile] -> shade

Without 64-bit atomics the chunk loop runs twice (PHASE_DEPTH, then PHASE_ID).
"""

from __future__ import annotations

from dataclasses import dataclass

from .packing import CHUNK_STRIDE, STATUS_RECORDS

WG_LINEAR = 64          # workgroup size of the 1-D passes (transform, setup, bin_scatter)
MAX_GROUPS = 65535


@dataclass(frozen=True)
class Bind:
    """A buffer (or a byte range of it) bound at one binding slot."""

    buffer: str
    offset: int = 0
    size: int | None = None


@dataclass(frozen=True)
class Clear:
    """Zero-fill a buffer (or a byte range of it)."""

    buffer: str
    offset: int = 0
    size: int | None = None


@dataclass(frozen=True)
class Dispatch:
    """One compute pass: shader ``name`` with ``defines``, bind groups, and a grid that is
    either fixed or read from ``indirect`` (buffer name, byte offset)."""

    name: str
    defines: frozenset[str]
    groups: tuple[tuple[Bind, ...], ...]
    grid: tuple[int, int, int] = (0, 0, 0)
    indirect: tuple[str, int] | None = None


Step = Clear | Dispatch


def linear_grid(n: int, wg: int = WG_LINEAR) -> tuple[int, int, int]:
    """Workgroups for n invocations, folded into rows of at most 65,535."""
    groups = -(-n // wg)
    if groups <= MAX_GROUPS:
        return (groups, 1, 1)
    return (MAX_GROUPS, -(-groups // MAX_GROUPS), 1)


# shade's optional outputs: buffer -> define that makes shade write it
SHADE_OUTPUTS = {"out_linear": "OUT_LINEAR", "out_depth": "OUT_DEPTH", "out_normal": "OUT_NORMAL",
                 "out_ids": "OUT_IDS"}


def build_plan(num_vertices: int, chunks: list[tuple[int, int]], width: int, height: int,
               vis64: bool, outputs: frozenset[str], gouraud: bool) -> list[Step]:
    """Every step of one frame, in order. ``outputs`` names the output buffers to write
    (``out_color`` always); the others are bound to the placeholder buffer ``unused``.
    ``gouraud``: some material uses Gouraud shading, so vertices are lit first."""
    steps: list[Step] = [Clear("vis"), Clear("status")]
    if num_vertices:
        steps.append(Dispatch("transform", frozenset(), ((
            Bind("frame"), Bind("positions"), Bind("normals"), Bind("vert_instance"),
            Bind("instances"), Bind("world_pos"), Bind("world_normal"), Bind("clip")),),
            linear_grid(num_vertices)))
    if num_vertices and gouraud:
        steps.append(Dispatch("light_vertices", frozenset(), ((
            Bind("frame"), Bind("vert_instance"), Bind("instances"), Bind("materials"), Bind("lights"),
            Bind("world_pos"), Bind("world_normal"), Bind("vertex_color")),), linear_grid(num_vertices)))
    phases = [frozenset({"VIS64"})] if vis64 else [frozenset({"PHASE_DEPTH"}), frozenset({"PHASE_ID"})]
    vis = (Bind("vis"),)
    for defines in phases:
        for i, (_, count) in enumerate(chunks):
            steps += [
                Clear("status", 4 * STATUS_RECORDS, 4),
                Clear("tile_count"),
                Clear("tile_fill"),
                Dispatch("setup", defines, ((
                    Bind("frame"), Bind("chunk", i * CHUNK_STRIDE, 16), Bind("faces"),
                    Bind("vert_instance"), Bind("instances"), Bind("materials"), Bind("clip"),
                    Bind("records"), Bind("tile_count"), Bind("status")), vis),
                    linear_grid(count)),
                Dispatch("bin_scan", frozenset(), ((
                    Bind("frame"), Bind("tile_count"), Bind("tile_offset"), Bind("tile_queue"),
                    Bind("status"), Bind("dispatch")),), (1, 1, 1)),
                Dispatch("bin_scatter", frozenset(), ((
                    Bind("frame"), Bind("records"), Bind("tile_offset"), Bind("tile_fill"),
                    Bind("tile_list"), Bind("status")),), indirect=("dispatch", 0)),
                Dispatch("raster_tile", defines, ((
                    Bind("frame"), Bind("records"), Bind("tile_offset"), Bind("tile_count"),
                    Bind("tile_queue"), Bind("tile_list"), Bind("status")), vis),
                    indirect=("dispatch", 12)),
            ]
    shade_defines = frozenset(d for b, d in SHADE_OUTPUTS.items() if b in outputs)
    steps.append(Dispatch("shade", shade_defines, ((
        Bind("frame"), Bind("vis"), Bind("faces"), Bind("vert_instance"), Bind("instances"),
        Bind("materials"), Bind("lights"), Bind("world_pos"), Bind("world_normal"),
        Bind("vertex_color" if gouraud else "unused_read"), Bind("out_color"),
        *(Bind(b if b in outputs else "unused") for b in SHADE_OUTPUTS), Bind("clip")),),
        (-(-width // 8), -(-height // 8), 1)))
    return steps
