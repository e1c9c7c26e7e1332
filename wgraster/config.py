"""FrameConfig: everything that sizes one frame's plan and buffers (image, chunks, outputs,
shader variants, capacities), and the workgroup grids derived from it, in one object."""

from __future__ import annotations

from dataclasses import dataclass

from .layouts import TILE

WG_LINEAR = 64          # workgroup size of the 1-D passes (tessellate, transform, cull_clusters,
                        # clip, bin_count, bin_scatter, light_vertices, background)
BLOCK_W, BLOCK_H = 4, 2  # shade's blocks of pixels (BLOCK_W, BLOCK_H in shared/blocks.wgsl)
MAX_GROUPS = 65535      # workgroups per grid dimension
MAX_CHUNK = 1 << 22     # triangles per setup chunk


@dataclass(frozen=True)
class ShadowMap:
    """Where shadow view k of the frame lives: resolution and first texel in shadow_maps."""

    resolution: int
    offset: int


@dataclass(frozen=True)
class FrameConfig:
    """One frame's sizes and variants. The plan (``plan.build_plan``) and the buffer pool
    (``resources.BUFFERS``) read everything they size from here.

    ``outputs``: the output buffers shade writes (``out_color`` always).
    ``gouraud``: some material uses Gouraud shading, so vertices are lit first.
    ``shadows``: the shadow maps rendered first (depth only, both faces, 32-bit atomics).
    ``features``: lighting features the frame uses (``AREA_LIGHTS``, ``LOCAL_LIGHTS``,
    ``SPOT_LIGHTS``, ``LIGHT_COUNT=n`` for a small fixed number of lights; ``DETAIL``
    texture maps, ``PBR`` materials, ``VERTEX_COLORS``; ``TEXEL_FORMATS=mask``).
    ``generated``: vertices the tessellate pass computes (geometric displacement).
    ``occlusion_culling``: tile occlusion culling of large triangles in the tile lists.
    ``cluster_culling``: clusters that face away or lie outside the view are not set up.
    ``single_instance``: the scene draws one mesh node (instance 0 everywhere, so its loads
    have one index for every lane).
    ``transform``: the world-space vertices must be (re)computed; false when their buffers
    still hold this geometry under these node transforms.
    ``samples``: samples per pixel (samples.PATTERNS); above 1 each sample is rasterized
    into its own layer of ``vis_samples`` and edge pixels are resolved from them.
    ``layered``: the alpha modes other than opaque that some drawn material has ("mask",
    "blend"): their triangles are rasterized by raster_layers and composited, in
    ``layer_rounds`` rounds of LAYER_SLOTS fragments per pixel; ``aovs_nearest``: the AOVs
    are those of the nearest surface of alpha > 0 (else the nearest opaque one).
    The capacities are those of the growable buffers (records, tile lists, clip list) and
    the triangles per setup chunk.
    """

    width: int
    height: int
    vis64: bool
    num_vertices: int
    num_triangles: int
    outputs: frozenset[str]
    gouraud: bool = False
    shadows: tuple[ShadowMap, ...] = ()
    features: frozenset[str] = frozenset()
    generated: int = 0
    occlusion_culling: bool = True
    cluster_culling: bool = True
    single_instance: bool = False
    transform: bool = True
    samples: int = 1
    layered: frozenset[str] = frozenset()
    layer_rounds: int = 1
    aovs_nearest: bool = False
    chunk_triangles: int = MAX_CHUNK
    record_capacity: int = 1 << 12
    list_capacity: int = 1 << 14
    clip_capacity: int = 1 << 10

    @property
    def chunks(self) -> list[tuple[int, int]]:
        """(first triangle, count) of each setup chunk."""
        n, c = self.num_triangles, self.chunk_triangles
        return [(s, min(c, n - s)) for s in range(0, n, c)]

    @property
    def pixels(self) -> int:
        return self.width * self.height

    @property
    def tiles(self) -> tuple[int, int]:
        """The main view's tile grid (TILE x TILE pixels)."""
        return -(-self.width // TILE), -(-self.height // TILE)

    @property
    def max_tiles(self) -> int:
        """Tiles of the largest view, the camera's or a shadow map's (the tile arrays)."""
        tx, ty = self.tiles
        return max([tx * ty] + [(s.resolution // TILE) ** 2 for s in self.shadows])

    @property
    def shade_blocks(self) -> int:
        """Blocks of BLOCK_W x BLOCK_H pixels in the image (background's threads)."""
        return -(-self.width // BLOCK_W) * -(-self.height // BLOCK_H)

    @property
    def sample_layer(self) -> int:
        """Keys (8 bytes each) from one sample's layer of vis_samples to the next: the pixels
        rounded up so that each layer starts on a 256-byte binding offset."""
        return -(-self.pixels // 32) * 32

    @property
    def shadow_texels(self) -> int:
        return sum(s.resolution ** 2 for s in self.shadows)


def linear_grid(n: int) -> tuple[int, int, int]:
    """Workgroups of WG_LINEAR for n invocations, folded into rows of at most MAX_GROUPS."""
    groups = -(-n // WG_LINEAR)
    if groups <= MAX_GROUPS:
        return (groups, 1, 1)
    return (MAX_GROUPS, -(-groups // MAX_GROUPS), 1)
