"""The frame plan: the ordered list of buffer clears, copies and compute dispatches of one frame.

The plan only names passes, buffers and sizes; ``renderer.py`` executes it. Reading this
file top to bottom is reading the pipeline:

    [tessellate] -> [transform] -> [per shadow map: raster (depth only)] ->
    [light_vertices] -> raster -> background (lists the 4 x 2 pixel blocks with geometry,
    writes the background into the others) -> shade (every pixel of the listed blocks: a
    thread per block where its covered pixels show one triangle, other dispatches for those
    that show two and those that show three or four, else a thread per pixel)
    where raster = per chunk of triangles: [clear bins, cull_clusters (clusters of 64
    triangles that face away or lie outside the view are not listed), setup (+ small-triangle
    raster), clip (the triangles setup put on the clip list), bin_count (tile counts and occluders
    of the large triangles), bin_scan, bin_scatter, raster_tile]

Without 64-bit atomics the chunk loop runs twice (PHASE_DEPTH, then PHASE_ID). Transform
writes world-space vertices only (every raster view computes its clip coordinates from them),
so it is left out of frames whose geometry and node transforms are those of the last frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from .clusters import CLUSTER
from .packing import (
    CHUNK_STRIDE,
    FRAME_BYTES,
    FRAME_RAYS_OFFSET,
    STATUS_CLIP,
    STATUS_RECORDS,
    VIEW_PLANES_BYTES,
    VIEW_PLANES_STRIDE,
    VIEW_RAYS_BYTES,
)

# word offsets of the indirect grids in the dispatch buffer (DISPATCH_* in shared/dispatch.wgsl)
DISPATCH_BIN_SCATTER, DISPATCH_RASTER_TILE, DISPATCH_BIN_COUNT, DISPATCH_CLIP = 0, 3, 6, 9

WG_LINEAR = 64          # workgroup size of the 1-D passes (tessellate, transform, cull_clusters,
                        # clip, bin_count, bin_scatter, light_vertices, background)
BLOCK_W, BLOCK_H = 4, 2  # shade's blocks of pixels (BLOCK_W, BLOCK_H in shared/outputs.wgsl)
# shade's four grids and list lengths in the shade_grid buffer (outputs.wgsl)
GRID_PIXELS, GRID_COHERENT, GRID_PAIRS, GRID_FEW, GRID_WORDS = 0, 4, 8, 12, 16
MAX_GROUPS = 65535
SHADOW_LABEL = "shadow "    # prefix of the shadow views' pass names in Frame.timings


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
class Copy:
    """Copy ``size`` bytes from ``src`` at ``src_offset`` to ``dst`` at ``dst_offset``."""

    src: str
    src_offset: int
    dst: str
    dst_offset: int
    size: int


@dataclass(frozen=True)
class Dispatch:
    """One compute pass: shader ``name`` with ``defines``, bind groups, and a grid that is
    either fixed or read from ``indirect`` (buffer name, byte offset)."""

    name: str
    defines: frozenset[str]
    groups: tuple[tuple[Bind, ...], ...]
    grid: tuple[int, int, int] = (0, 0, 0)
    indirect: tuple[str, int] | None = None
    label: str = ""         # name in frame.timings; the shader name when empty

    @property
    def timing_name(self) -> str:
        return self.label or self.name


Step = Clear | Copy | Dispatch


def linear_grid(n: int) -> tuple[int, int, int]:
    """Workgroups of WG_LINEAR for n invocations, folded into rows of at most 65,535."""
    groups = -(-n // WG_LINEAR)
    if groups <= MAX_GROUPS:
        return (groups, 1, 1)
    return (MAX_GROUPS, -(-groups // MAX_GROUPS), 1)


# shade's optional outputs: buffer -> define that makes shade write it
SHADE_OUTPUTS = {"out_linear": "OUT_LINEAR", "out_depth": "OUT_DEPTH", "out_normal": "OUT_NORMAL",
                 "out_ids": "OUT_IDS"}


@dataclass(frozen=True)
class ShadowMap:
    """Where shadow view k of the frame lives: resolution and first texel in shadow_maps."""

    resolution: int
    offset: int


def _raster(frame: Bind, vis: Bind, defines: frozenset[str], chunks: list[tuple[int, int]],
            label: str, binning: frozenset[str], culling: frozenset[str], view: int) -> list[Step]:
    """Setup, clipping, binning and tile raster of every chunk of triangles into one
    visibility target. Setup sizes the clip grid as it fills the clip list, setup and clip
    size the bin_count grid as they add records, bin_scan sizes bin_scatter's and
    raster_tile's."""
    steps: list[Step] = []
    for i, (start, count) in enumerate(chunks):
        chunk = Bind("chunk", i * CHUNK_STRIDE, 16)
        steps += [
            Clear("cluster_grid"),
            Clear("cluster_list"),
            Dispatch("cull_clusters", culling | (defines & {"DEPTH_ONLY"}), ((
                frame, chunk, Bind("clusters"), Bind("faces"), Bind("vert_instance"), Bind("instances"),
                Bind("cluster_list"), Bind("cluster_grid"),
                Bind("view_planes", VIEW_PLANES_STRIDE * view, VIEW_PLANES_BYTES)),),
                linear_grid((start + count - 1) // CLUSTER - start // CLUSTER + 1), label=label + "cull_clusters"),
            Clear("status", 4 * STATUS_RECORDS, 4),
            Clear("status", 4 * STATUS_CLIP, 4),
            Clear("dispatch"),
            Clear("tile_count"),
            Clear("tile_fill"),
            Clear("tile_occluder"),
            Clear("tile_wide"),
            Dispatch("setup", defines, ((
                frame, chunk, Bind("faces"), Bind("vert_instance"), Bind("instances"), Bind("materials"),
                Bind("world_pos"), Bind("records"), Bind("status"), Bind("clip_list"), Bind("dispatch"),
                Bind("cluster_list")), (vis,)), indirect=("cluster_grid", 0), label=label + "setup"),
            # the clip pass grows bin_count's grid in `dispatch`, so it reads its own from a copy
            Copy("dispatch", 4 * DISPATCH_CLIP, "clip_grid", 0, 12),
            Dispatch("clip", defines, ((
                frame, Bind("faces"), Bind("vert_instance"), Bind("instances"), Bind("materials"),
                Bind("records"), Bind("status"), Bind("clip_list"), Bind("dispatch")),
                (vis,)), indirect=("clip_grid", 0), label=label + "clip"),
            Dispatch("bin_count", binning, ((
                frame, Bind("records"), Bind("tile_count"), Bind("tile_occluder"), Bind("status")),),
                indirect=("dispatch", 4 * DISPATCH_BIN_COUNT), label=label + "bin_count"),
            Dispatch("bin_scan", frozenset(), ((
                frame, Bind("tile_count"), Bind("tile_offset"), Bind("tile_queue"), Bind("status"),
                Bind("dispatch")),), (1, 1, 1), label=label + "bin_scan"),
            Dispatch("bin_scatter", binning, ((
                frame, Bind("records"), Bind("tile_offset"), Bind("tile_fill"), Bind("tile_list"),
                Bind("status"), Bind("tile_occluder"), Bind("tile_count"), Bind("tile_wide")),),
                indirect=("dispatch", 4 * DISPATCH_BIN_SCATTER),
                label=label + "bin_scatter"),
            Dispatch("raster_tile", defines, ((
                frame, Bind("records"), Bind("tile_offset"), Bind("tile_count"), Bind("tile_fill"),
                Bind("tile_wide"), Bind("tile_queue"), Bind("tile_list"), Bind("status")), (vis,)),
                indirect=("dispatch", 4 * DISPATCH_RASTER_TILE),
                label=label + "raster_tile"),
        ]
    return steps


def build_plan(num_vertices: int, chunks: list[tuple[int, int]], width: int, height: int,
               vis64: bool, outputs: frozenset[str], gouraud: bool,
               shadows: list[ShadowMap], features: frozenset[str], generated: int,
               occlusion_culling: bool = True, cluster_culling: bool = True,
               single_instance: bool = False, transform: bool = True) -> list[Step]:
    """Every step of one frame, in order. ``outputs`` names the output buffers to write
    (``out_color`` always); the others are bound to the placeholder buffer ``unused``.
    ``gouraud``: some material uses Gouraud shading, so vertices are lit first.
    ``shadows``: the shadow maps to render first (depth only, both faces, 32-bit atomics).
    ``features``: lighting features the frame uses (``AREA_LIGHTS``, ``LOCAL_LIGHTS``,
    ``SPOT_LIGHTS``, ``DETAIL``, and ``LIGHT_COUNT=n`` for a small fixed number of lights);
    shading passes are compiled with those (and ``SHADOWS`` when there are shadow maps) only.
    ``generated``: vertices the tessellate pass computes (geometric displacement) first.
    ``occlusion_culling``: tile occlusion culling of large triangles in the tile lists.
    ``cluster_culling``: clusters of triangles that face away from the camera or lie outside
    the view are not set up.
    ``single_instance``: the scene draws one mesh node, so transform and shade are compiled
    with ``SINGLE_INSTANCE`` (instance 0 everywhere: its loads have one index for every
    lane).
    ``transform``: the world-space vertices must be (re)computed; false when their buffers
    still hold this geometry under these node transforms (tessellated vertices are always
    recomputed)."""
    binning = frozenset() if occlusion_culling else frozenset({"NO_OCCLUSION_CULLING"})
    culling = frozenset() if cluster_culling else frozenset({"NO_CLUSTER_CULLING"})
    lighting = features | ({"SHADOWS"} if shadows else set())
    instance = frozenset({"SINGLE_INSTANCE"}) if single_instance else frozenset()
    steps: list[Step] = [Clear("vis"), Clear("status")]
    if shadows:
        steps.append(Clear("shadow_maps"))
    if generated:
        steps.append(Dispatch("tessellate", frozenset(), ((
            Bind("tess_params"), Bind("tess_rows"), Bind("tess_source"), Bind("vert_instance"),
            Bind("instances"), Bind("materials"), Bind("textures"), Bind("texels"), Bind("positions"),
            Bind("normals"), Bind("uvs")),), linear_grid(generated)))
    if num_vertices and (transform or generated):
        steps.append(Dispatch("transform", instance, ((
            Bind("frame"), Bind("positions"), Bind("normals"), Bind("vert_instance"), Bind("instances"),
            Bind("world_pos"), Bind("world_normal")),), linear_grid(num_vertices)))
    if num_vertices:
        for k, sm in enumerate(shadows):
            frame = Bind("shadow_frames", k * FRAME_BYTES, FRAME_BYTES)
            target = Bind("shadow_maps", 4 * sm.offset, 4 * sm.resolution ** 2)
            steps += _raster(frame, target, frozenset({"DEPTH_ONLY"}), chunks, SHADOW_LABEL,
                             binning, culling, k + 1)
    if num_vertices and gouraud:
        steps.append(Dispatch("light_vertices", frozenset(lighting), ((
            Bind("frame"), Bind("vert_instance"), Bind("instances"), Bind("materials"), Bind("lights"),
            Bind("world_pos"), Bind("world_normal"), Bind("vertex_color"), *_shadow_binds(shadows),
            Bind("textures"), Bind("texels")),),
            linear_grid(num_vertices)))
    phases = [frozenset({"VIS64"})] if vis64 else [frozenset({"PHASE_DEPTH"}), frozenset({"PHASE_ID"})]
    for defines in phases:
        steps += _raster(Bind("frame"), Bind("vis"), defines, chunks, "", binning, culling, 0)
    out_defines = frozenset(d for b, d in SHADE_OUTPUTS.items() if b in outputs)
    out_binds = tuple(Bind(b if b in outputs else "unused") for b in SHADE_OUTPUTS)
    steps += [
        Clear("shade_grid"),
        Dispatch("background", out_defines | ({"ALIGNED_BLOCKS"} if width % BLOCK_W == 0 else set()), ((
            Bind("frame"), Bind("vis"), Bind("pixel_blocks"), Bind("shade_grid"), Bind("out_color"),
            *out_binds, Bind("coherent_blocks"), Bind("few_blocks")),), linear_grid(shade_blocks(width, height))),
    ]
    # coherent, pair and few blocks one thread per block (COHERENT, PAIRS, FEW), the others
    # one thread per pixel
    for variant, blocks, grid in ((frozenset({"COHERENT"}), "coherent_blocks", GRID_COHERENT),
                                  (frozenset({"COHERENT", "PAIRS"}), "coherent_blocks", GRID_PAIRS),
                                  (frozenset({"COHERENT", "FEW"}), "few_blocks", GRID_FEW),
                                  (frozenset(), "pixel_blocks", GRID_PIXELS)):
        steps.append(Dispatch("shade", out_defines | lighting | variant | instance, ((
            Bind("frame"), Bind("vis"), Bind("faces"), Bind("vert_instance"), Bind("instances"),
            Bind("materials"), Bind("lights"), Bind("world_pos"), Bind("world_normal"),
            Bind("vertex_color" if gouraud else "unused_read"), Bind("out_color"), *out_binds,
            *_shadow_binds(shadows), Bind("uvs"), Bind("textures"), Bind("texels"),
            Bind(blocks), Bind("frame", FRAME_RAYS_OFFSET, VIEW_RAYS_BYTES), Bind("shade_grid")),),
            indirect=("shade_grid", 4 * grid)))
    return steps


def shade_blocks(width: int, height: int) -> int:
    """Blocks of BLOCK_W x BLOCK_H pixels in the image (background's threads)."""
    return -(-width // BLOCK_W) * -(-height // BLOCK_H)


def _shadow_binds(shadows: list[ShadowMap]) -> tuple[Bind, Bind]:
    if shadows:
        return Bind("shadow_views"), Bind("shadow_maps")
    return Bind("unused_read"), Bind("unused_read")
