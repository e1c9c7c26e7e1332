"""The frame plan: the ordered list of buffer clears, copies and compute dispatches of one frame.

The plan only names passes, buffers and sizes; ``executor.py`` runs it. Reading this
file top to bottom is reading the pipeline:

    [tessellate] -> [transform] -> [per shadow map: raster (depth only)] ->
    [light_vertices] -> raster -> background (lists the 4 x 2 pixel blocks with geometry,
    writes the background into the others) -> shade (every pixel of the listed blocks: a
    thread per block where its covered pixels show one triangle, other dispatches for those
    that show two and those that show three or four, else a thread per pixel) ->
    [edges (the coverage output; with several samples per pixel, lists the pixels whose
    samples differ from their centre) -> resolve (the listed pixels' colour from their
    samples)]; with several samples per pixel, raster fills a layer of the visibility
    buffer per sample after the pixel centres' (SAMPLES)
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

from .config import BLOCK_W, FrameConfig, linear_grid
from .layouts import CLUSTER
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
from .shaders import Modules, ShaderSource, shader_bindings

# word offsets of the indirect grids in the dispatch buffer (DISPATCH_* in shared/dispatch.wgsl)
DISPATCH_BIN_SCATTER, DISPATCH_RASTER_TILE, DISPATCH_BIN_COUNT, DISPATCH_CLIP = 0, 3, 6, 9
DISPATCH_BYTES = 48
# the grids and list lengths in the shade_grid buffer (shared/blocks.wgsl): shade's four, resolve's
GRID_PIXELS, GRID_COHERENT, GRID_PAIRS, GRID_FEW, GRID_EDGES, GRID_WORDS = 0, 4, 8, 12, 16, 20
SHADOW_LABEL = "shadow "    # prefix of the shadow views' pass names in Frame.timings


class PlanError(ValueError):
    """A dispatch's bindings do not match the buffers its shader declares."""


@dataclass(frozen=True)
class Bind:
    """A buffer (or a byte range of it) bound to one of a pass's declared variables."""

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
    """One compute pass: shader ``name`` with ``defines``, the buffer bound to each variable
    the shader declares (``binds``: (WGSL name, Bind) pairs, sorted by name), and a grid that
    is either fixed or read from ``indirect`` (buffer name, byte offset). The shader is the
    package's ``wgsl/<name>.wgsl`` unless ``source`` is given, with the shared modules of
    ``modules`` replaced. Build it with ``dispatch``, which checks the names against the
    shader."""

    name: str
    defines: frozenset[str]
    binds: tuple[tuple[str, Bind], ...]
    grid: tuple[int, int, int] = (0, 0, 0)
    indirect: tuple[str, int] | None = None
    label: str = ""         # name in frame.timings; the shader name when empty
    source: ShaderSource | None = None
    modules: Modules = ()

    @property
    def timing_name(self) -> str:
        return self.label or self.name

    def bound(self, variable: str) -> Bind:
        """The buffer bound to the shader's variable ``variable``."""
        return dict(self.binds)[variable]


Step = Clear | Copy | Dispatch


def dispatch(name: str, defines: frozenset[str], binds: dict[str, Bind | str], *,
             grid: tuple[int, int, int] = (0, 0, 0), indirect: tuple[str, int] | None = None,
             label: str = "", source: ShaderSource | None = None, modules: Modules = ()) -> Dispatch:
    """A Dispatch of pass ``name`` (from ``source`` and ``modules`` when given) binding each
    of its declared variables (WGSL names) to a buffer (a name stands for the whole buffer).
    Raises PlanError when a declared variable is left unbound or a name is not declared by
    the pass under these defines."""
    full = {k: Bind(v) if isinstance(v, str) else v for k, v in binds.items()}
    declared = shader_bindings(name, defines, source, modules)
    missing, extra = sorted(declared.keys() - full.keys()), sorted(full.keys() - declared.keys())
    if missing or extra:
        raise PlanError(f"pass {name} (defines {sorted(defines)}): "
                        + "; ".join(([f"unbound {missing}"] if missing else [])
                                    + ([f"not declared {extra}"] if extra else [])))
    return Dispatch(name, defines, tuple(sorted(full.items())), grid, indirect, label, source, modules)


def same(*names: str) -> dict[str, str]:
    """Bindings of variables to the buffers of the same name."""
    return {n: n for n in names}


# shade's optional outputs: buffer -> define that makes shade write it
SHADE_OUTPUTS = {"out_linear": "OUT_LINEAR", "out_depth": "OUT_DEPTH", "out_normal": "OUT_NORMAL",
                 "out_ids": "OUT_IDS"}


# what the tile passes (raster_tile, raster_layers) read of the binning
TILE_LISTS = same("records", "tile_offset", "tile_count", "tile_fill", "tile_wide", "tile_queue", "tile_list", "status")


def _tile_raster(frame: Bind, vis: Bind, defines: frozenset[str], label: str) -> Dispatch:
    """raster_tile into visibility target ``vis`` (the chunks' last pass)."""
    layers = {"sample_positions": "sample_positions"} if any(d.startswith("SAMPLES=") for d in defines) else {}
    return dispatch("raster_tile", defines, {"frame": frame, "vis": vis, **layers, **TILE_LISTS},
                    indirect=("dispatch", 4 * DISPATCH_RASTER_TILE), label=label + "raster_tile")


def _raster(frame: Bind, vis: Bind, defines: frozenset[str], chunks: list[tuple[int, int]],
            label: str, binning: frozenset[str], culling: frozenset[str], view: int,
            tile_pass: Dispatch | None = None) -> list[Step]:
    """Setup, clipping, binning and tile raster of every chunk of triangles into one
    visibility target (with SAMPLES=N in ``defines``, its N + 1 layers). Setup sizes the clip
    grid as it fills the clip list, setup and clip size the bin_count grid as they add
    records, bin_scan sizes bin_scatter's and raster_tile's. ``tile_pass``: the dispatch that
    ends each chunk instead of raster_tile (raster_layers)."""
    layers = {"sample_positions": "sample_positions"} if any(d.startswith("SAMPLES=") for d in defines) else {}
    last = tile_pass or _tile_raster(frame, vis, defines, label)
    steps: list[Step] = []
    for i, (start, count) in enumerate(chunks):
        chunk = Bind("chunk", i * CHUNK_STRIDE, 16)
        steps += [
            Clear("cluster_grid"),
            Clear("cluster_list"),
            dispatch("cull_clusters", culling | (defines & {"DEPTH_ONLY"}), {
                "frame": frame, "chunk": chunk, "dispatch": "cluster_grid",
                "view_planes": Bind("view_planes", VIEW_PLANES_STRIDE * view, VIEW_PLANES_BYTES),
                **same("clusters", "faces", "vert_instance", "instances", "cluster_list")},
                grid=linear_grid((start + count - 1) // CLUSTER - start // CLUSTER + 1),
                label=label + "cull_clusters"),
            Clear("status", 4 * STATUS_RECORDS, 4),
            Clear("status", 4 * STATUS_CLIP, 4),
            Clear("dispatch"),
            Clear("tile_count"),
            Clear("tile_fill"),
            Clear("tile_occluder"),
            Clear("tile_wide"),
            dispatch("setup", defines, {
                "frame_uniform": frame, "chunk": chunk, "vis": vis, **layers,
                **same("faces", "vert_instance", "instances", "materials", "world_pos", "records", "status",
                       "clip_list", "dispatch", "cluster_list")},
                indirect=("cluster_grid", 0), label=label + "setup"),
            # the clip pass grows bin_count's grid in `dispatch`, so it reads its own from a copy
            Copy("dispatch", 4 * DISPATCH_CLIP, "clip_grid", 0, 12),
            dispatch("clip", defines, {
                "frame": frame, "vis": vis, **layers,
                **same("faces", "vert_instance", "instances", "materials", "records", "status", "clip_list",
                       "dispatch")},
                indirect=("clip_grid", 0), label=label + "clip"),
            dispatch("bin_count", binning, {
                "frame": frame, **same("records", "tile_count", "tile_occluder", "status")},
                indirect=("dispatch", 4 * DISPATCH_BIN_COUNT), label=label + "bin_count"),
            dispatch("bin_scan", frozenset(), {
                "frame": frame, **same("tile_count", "tile_offset", "tile_queue", "status", "dispatch")},
                grid=(1, 1, 1), label=label + "bin_scan"),
            dispatch("bin_scatter", binning, {
                "frame": frame, **same("records", "tile_offset", "tile_fill", "tile_list", "status",
                                       "tile_occluder", "tile_count", "tile_wide")},
                indirect=("dispatch", 4 * DISPATCH_BIN_SCATTER), label=label + "bin_scatter"),
            last,
        ]
    return steps


def _shading(c: FrameConfig, frame: Bind, rays: Bind, shadows: dict[str, str]) -> dict[str, Bind | str]:
    """What shading reads (shared/shading.wgsl) in a view whose frame constants and rays are
    ``frame`` and ``rays``, with the shadow maps of ``shadows``."""
    return {"frame_uniform": frame, "rays_uniform": rays,
            "vertex_color": "vertex_color" if c.gouraud else "unused_read", **shadows,
            **same("faces", "vert_instance", "instances", "materials", "lights", "world_pos", "world_normal", "uvs",
                   "textures", "texels", "colors")}


def build_plan(config: FrameConfig) -> list[Step]:
    """Every step of one frame, in order (see the module docstring). Output buffers the
    frame does not write are bound to the placeholder buffer ``unused``; shading passes are
    compiled with the frame's lighting features (and ``SHADOWS`` when there are shadow
    maps) only."""
    c = config
    chunks = c.chunks
    binning = frozenset() if c.occlusion_culling else frozenset({"NO_OCCLUSION_CULLING"})
    culling = frozenset() if c.cluster_culling else frozenset({"NO_CLUSTER_CULLING"})
    lighting = c.features | ({"SHADOWS"} if c.shadows else set())
    instance = frozenset({"SINGLE_INSTANCE"}) if c.single_instance else frozenset()
    no_shadows = {"shadow_views": "unused_read", "shadow_maps": "unused_read"}
    shadow_binds = same("shadow_views", "shadow_maps") if c.shadows else no_shadows
    # with mask or blend materials the visibility buffer and the shadow maps hold the opaque
    # triangles, raster_layers the others (transparency.md); layered triangles are never
    # occluders of a tile
    opaque = frozenset({"OPAQUE_ONLY"}) if c.layered else frozenset()
    layer_binning = binning | {"NO_OCCLUSION_CULLING"}
    steps: list[Step] = [Clear("vis"), Clear("status")]
    if c.shadows:
        steps.append(Clear("shadow_maps"))
    if c.generated:
        steps.append(dispatch("tessellate", frozenset(), {
            "params": "tess_params", **same("tess_rows", "tess_source", "vert_instance", "instances", "materials",
                                            "textures", "texels", "positions", "normals", "uvs")},
            grid=linear_grid(c.generated)))
    if c.num_vertices and (c.transform or c.generated):
        steps.append(dispatch("transform", instance, same(
            "frame", "positions", "normals", "vert_instance", "instances", "world_pos", "world_normal"),
            grid=linear_grid(c.num_vertices)))
    if c.num_vertices:
        for k, sm in enumerate(c.shadows):
            frame = Bind("shadow_frames", k * FRAME_BYTES, FRAME_BYTES)
            target = Bind("shadow_maps", 4 * sm.offset, 4 * sm.resolution ** 2)
            steps += _raster(frame, target, frozenset({"DEPTH_ONLY"}) | opaque, chunks, SHADOW_LABEL,
                             binning, culling, k + 1)
            if "mask" in c.layered:
                # the cut-outs of mask materials, over the opaque casters' depths
                rays = Bind("shadow_frames", k * FRAME_BYTES + FRAME_RAYS_OFFSET, VIEW_RAYS_BYTES)
                cutout = dispatch("raster_layers", frozenset({"DEPTH_ONLY"}) | c.features, {
                    "depth_target": target, **TILE_LISTS, **_shading(c, frame, rays, no_shadows)},
                    indirect=("dispatch", 4 * DISPATCH_RASTER_TILE), label=SHADOW_LABEL + "mask raster_layers")
                steps += _raster(frame, target, frozenset({"DEPTH_ONLY", "LAYERED"}), chunks, SHADOW_LABEL + "mask ",
                                 layer_binning, culling, k + 1, cutout)
    if c.num_vertices and c.gouraud:
        steps.append(dispatch("light_vertices", frozenset(lighting), {
            **same("frame", "vert_instance", "instances", "materials", "lights", "world_pos", "world_normal",
                   "vertex_color", "textures", "texels", "colors"), **shadow_binds},
            grid=linear_grid(c.num_vertices)))
    phases = [frozenset({"VIS64"})] if c.vis64 else [frozenset({"PHASE_DEPTH"}), frozenset({"PHASE_ID"})]
    layers = frozenset({f"SAMPLES={c.samples}"} if c.samples > 1 else ())
    for defines in phases:
        steps += _raster(Bind("frame"), Bind("vis"), defines | layers | opaque, chunks, "", binning, culling, 0)
    many = c.samples > 1
    centre = Bind("vis", 0, 8 * c.pixels)     # layer 0: the pixel centres
    # with several samples per pixel, shade keeps the centres' linear radiance for resolve,
    # and with layered materials, the opaque surface's for composite
    written = c.outputs | ({"out_linear"} if many or c.layered else set())
    out_defines = frozenset(d for b, d in SHADE_OUTPUTS.items() if b in written)
    out_binds = {b: b if b in written else "unused" for b in SHADE_OUTPUTS}
    # what shading reads (shared/shading.wgsl), for shade, resolve and composite
    shading = _shading(c, Bind("frame"), Bind("frame", FRAME_RAYS_OFFSET, VIEW_RAYS_BYTES), shadow_binds)
    # background's sample side: the coverage output, and the edge list for resolve (the
    # sample layers, after the centres')
    coverage = frozenset({"COVERAGE"}) if "out_coverage" in c.outputs else frozenset()
    samples_bind = {"vis_samples": Bind("vis", 8 * c.sample_layer, 8 * c.sample_layer * c.samples),
                    "edge_pixels": "edge_pixels"} if many else {}
    aligned = frozenset({"ALIGNED_BLOCKS"}) if c.width % BLOCK_W == 0 else frozenset()
    steps += [
        Clear("shade_grid"),
        dispatch("background", out_defines | layers | coverage | aligned, {
            "dispatch": "shade_grid", "vis": centre, **out_binds, **samples_bind,
            **({"out_coverage": "out_coverage"} if coverage else {}),
            **same("frame", "pixel_blocks", "out_color", "coherent_blocks", "few_blocks")},
            grid=linear_grid(c.shade_blocks)),
    ]
    # coherent, pair and few blocks one thread per block (COHERENT, PAIRS, FEW), the others
    # one thread per pixel
    for variant, blocks, grid in ((frozenset({"COHERENT"}), "coherent_blocks", GRID_COHERENT),
                                  (frozenset({"COHERENT", "PAIRS"}), "coherent_blocks", GRID_PAIRS),
                                  (frozenset({"COHERENT", "FEW"}), "few_blocks", GRID_FEW),
                                  (frozenset(), "pixel_blocks", GRID_PIXELS)):
        steps.append(dispatch("shade", out_defines | lighting | variant | instance, {
            "blocks": blocks, "lists": "shade_grid", "vis": centre, **out_binds, **shading, **same("out_color")},
            indirect=("shade_grid", 4 * grid)))
    if many:
        # the edge pixels' colour from their samples
        steps.append(dispatch("resolve", layers | lighting | instance, {
            "lists": "shade_grid", "vis": centre, **samples_bind, **shading,
            **same("out_color", "out_linear", "sample_positions")},
            indirect=("shade_grid", 4 * GRID_EDGES)))
    if c.layered:
        steps += _layers(c, phases[0], centre, layer_binning, culling, out_binds,
                         out_defines - {"OUT_LINEAR"} | lighting | instance, shading)
    return steps


def _layers(c: FrameConfig, vis_path: frozenset[str], centre: Bind, binning: frozenset[str],
            culling: frozenset[str], out_binds: dict[str, str], defines: frozenset[str],
            shading: dict[str, Bind | str]) -> list[Step]:
    """The layered materials' rounds (transparency.md): per round, raster_layers keeps up to
    LAYER_SLOTS fragments per pixel behind the last round's and in front of the opaque
    surface, composite shades them and blends them over what the pixel shows. The binning of
    a single chunk is done once and kept for every round."""
    steps: list[Step] = [Clear("layer_count")]
    aovs = frozenset({"AOV_NEAREST"}) if c.aovs_nearest else frozenset()
    for r in range(c.layer_rounds):
        first = frozenset({"FIRST_ROUND"}) if r == 0 else frozenset()
        binned = r == 0 or len(c.chunks) > 1     # round r runs (and sorts) the binning
        tile = dispatch("raster_layers", first | ({"SORT"} if binned else set()), {
            "frame_uniform": "frame", "vis": centre, **TILE_LISTS,
            **same("layers", "layer_count", "layer_limit", "layer_left", "tile_reach")},
            indirect=("dispatch", 4 * DISPATCH_RASTER_TILE), label="layers raster_layers")
        if binned:
            steps += _raster(Bind("frame"), Bind("vis"), vis_path | {"LAYERED"}, c.chunks, "layers ", binning,
                             culling, 0, tile)
        else:
            steps.append(tile)
        steps.append(dispatch("composite", defines | first | aovs, {
            **shading, **out_binds, **same("out_color", "out_linear", "layers", "layer_count", "layer_limit",
                                           "layer_accum", "layer_left", "status")},
            grid=linear_grid(c.shade_blocks), label="composite"))
    return steps
