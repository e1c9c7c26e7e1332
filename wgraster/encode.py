"""Encoding: scene + camera -> the named numpy arrays the passes read, and the keys that say
when an uploaded copy is still current. Pure (no GPU): the renderer uploads what it returns."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import layouts, samples
from . import packing as pk
from .camera import Camera
from .clusters import cluster_bounds, similarity_scale
from .config import FrameConfig, ShadowMap
from .scene import AreaLight, Light, Material, Node, PointLight, Scene, SpotLight, direct_lights
from .shadows import ShadowView
from .tessellation import pattern, tessellate
from .texture import Texture

# Light counts (besides ambient lights) for which the lighting code is compiled with a fixed
# count (LIGHT_COUNT): one pipeline per count, a loop of unknown length above it.
FIXED_LIGHT_COUNTS = 4

# Material attributes evaluated per pixel in shade, which Gouraud shading cannot apply
PIXEL_MAPS = ("texture", "specular_map", "bump_map", "normal_map", "emission_map", "occlusion_map", "relief")


def lighting_defines(lights: Iterable[Light]) -> frozenset[str]:
    """Defines of the lighting code (lighting.wgsl) for a frame with these lights: the code of
    point, spot and area lights compiled in only when the frame has them (a CPU backend would
    run it for every light), and the number of lights fixed when it is small."""
    lights = list(lights)
    count = len(direct_lights(lights))
    return frozenset(
        ({"AREA_LIGHTS"} if any(isinstance(li, AreaLight) for li in lights) else set()) |
        ({"LOCAL_LIGHTS"} if any(isinstance(li, PointLight | SpotLight) for li in lights) else set()) |
        ({"SPOT_LIGHTS"} if any(isinstance(li, SpotLight) for li in lights) else set()) |
        ({f"LIGHT_COUNT={count}"} if count <= FIXED_LIGHT_COUNTS else set()))


def material_defines(materials: Iterable[Material], vertex_colors: bool) -> frozenset[str]:
    """Defines of the shading code for a frame with these materials: texture maps (DETAIL),
    the glTF BRDF (PBR) and vertex colours (VERTEX_COLORS), each compiled in only when the
    frame uses it."""
    materials = list(materials)
    return frozenset(({"DETAIL"} if any(m.uses_textures for m in materials) else set()) |
                     ({"PBR"} if any(m.shading == "pbr" for m in materials) else set()) |
                     ({"VERTEX_COLORS"} if vertex_colors else set()))


def first_use_order(faces: np.ndarray, num_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """A renumbering of a mesh's vertices in the order its faces first use them (vertices no
    face uses last): ``order`` lists the old index of each new vertex, ``renumber`` maps old
    indices to new ones. Meshes often number their vertices far from their faces' order
    (an icosphere's midpoint vertices come level by level); the passes that gather a
    triangle's vertices (setup, shade) then hit memory the previous triangle brought into
    the cache. Outputs do not change: the same vertices, in another place."""
    idx = faces.reshape(-1).astype(np.int64)
    slots = np.arange(len(idx))
    first = np.full(num_vertices, len(idx), np.int64)
    np.minimum.at(first, idx, slots)                        # each vertex's first slot in the faces
    order = np.concatenate([idx[first[idx] == slots], np.flatnonzero(first == len(idx))])
    renumber = np.empty(num_vertices, np.int64)
    renumber[order] = np.arange(num_vertices)
    return order, renumber


def tess_level(material: Material) -> int:
    """Segments per edge of a geometrically displaced material's faces, 0 for an ordinary one."""
    return material.displacement.tessellation if material.displacement is not None else 0


@dataclass(frozen=True)
class MeshNodes:
    """The scene's nodes that draw a mesh, listed once per frame, with what every encoding
    step needs of them."""

    nodes: tuple[Node, ...]
    index: tuple[int, ...]           # each node's index in Scene.nodes (its instance_id)
    levels: tuple[int, ...]          # tessellation level per node (0: not displaced)
    materials: tuple[Material, ...]  # the distinct materials, in order of first use
    material_of: tuple[int, ...]     # each node's slot in ``materials``

    @property
    def triangle_counts(self) -> list[int]:
        """Triangles each node draws (a tessellated face counts its level^2 triangles)."""
        return [n.mesh.num_triangles * max(lv, 1) ** 2 for n, lv in zip(self.nodes, self.levels, strict=True)]

    @property
    def tri_offsets(self) -> list[int]:
        """Each node's first global triangle index."""
        return np.cumsum([0] + self.triangle_counts)[:-1].tolist()

    @cached_property
    def vertex_layout(self) -> tuple[list[int], list[int], int, int]:
        """Where each node's vertices go: its first **world** vertex (world_pos, world_normal,
        vertex_color: a copy per node), its mesh's first **model** vertex (positions,
        normals, uvs, colors: one copy per distinct mesh, shared by every node that draws
        it), and the world and model vertex counts. The vertices that tessellate generates
        for displaced nodes come first, at the same index in both (a displaced node shares
        nothing); then each node's and each distinct mesh's, in node order."""
        gen = [n.mesh.num_triangles * (lv + 1) * (lv + 2) // 2 if lv else 0
               for n, lv in zip(self.nodes, self.levels, strict=True)]
        world, model, mesh_base = [], [], {}
        g, w, m = 0, sum(gen), sum(gen)
        for n, lv, k in zip(self.nodes, self.levels, gen, strict=True):
            if lv:
                world.append(g)
                model.append(g)
                g += k
                continue
            world.append(w)
            w += len(n.mesh.positions)
            if id(n.mesh) not in mesh_base:
                mesh_base[id(n.mesh)] = m
                m += len(n.mesh.positions)
            model.append(mesh_base[id(n.mesh)])
        return world, model, w, m

    @property
    def vertex_delta(self) -> list[int]:
        """Each node's first world vertex minus its first model vertex (Instance.vertex_delta)."""
        world, model, _, _ = self.vertex_layout
        return [a - b for a, b in zip(world, model, strict=True)]

    @property
    def geometry_key(self) -> tuple:
        """Equal for two frames whose uploaded geometry is the same."""
        return tuple((n.mesh.version, lv) for n, lv in zip(self.nodes, self.levels, strict=True))


def mesh_nodes(scene: Scene) -> MeshNodes:
    """The frame's mesh nodes, after ``scene.validate()``: the first step of a render, before
    anything reads a light, node or material that may have changed since it was made."""
    scene.validate()
    pairs = [(i, n) for i, n in enumerate(scene.nodes) if n.mesh is not None]
    materials: list[Material] = []
    slot: dict[int, int] = {}
    material_of = []
    for _, n in pairs:
        if id(n.material) not in slot:
            slot[id(n.material)] = len(materials)
            materials.append(n.material)
        material_of.append(slot[id(n.material)])
    return MeshNodes(tuple(n for _, n in pairs), tuple(i for i, _ in pairs),
                     tuple(tess_level(n.material) for _, n in pairs), tuple(materials), tuple(material_of))


@dataclass(frozen=True)
class Geometry:
    """The uploaded geometry's counts: vertices (plain and generated by tessellate) and
    triangles; ``colors``: some mesh has vertex colours (else the colors buffer is a
    placeholder and the passes are compiled without them)."""

    num_vertices: int
    num_triangles: int
    num_generated: int
    colors: bool = False


def encode_geometry(mn: MeshNodes, max_binding: int) -> tuple[Geometry, dict[str, np.ndarray]]:
    """Positions, normals, uvs and colours of every distinct mesh once, each mesh's vertices
    in the order its faces first use them (first_use_order); faces (world vertex indices)
    and vertex -> instance of every mesh node; the clusters of its triangles
    (``MeshNodes.vertex_layout`` says where each goes). Geometrically displaced nodes get
    their tessellation pattern instead (their vertices are computed by the tessellate pass).
    When some mesh has vertex colours, ``colors`` holds every model vertex's (white for
    meshes without, the parent face's interpolated ones for generated vertices); else one
    placeholder entry."""
    nodes, levels = mn.nodes, mn.levels
    for mesh in {id(n.mesh): n.mesh for n in nodes}.values():
        mesh.validate()     # each upload: arrays may have been edited in place, then touch()ed
    counts = mn.triangle_counts
    offsets = np.cumsum([0] + counts).tolist()
    world_base, model_base, nv, nm = mn.vertex_layout
    gen_v = sum(n.mesh.num_triangles * (lv + 1) * (lv + 2) // 2 for n, lv in zip(nodes, levels, strict=True) if lv)
    nt = offsets[-1]
    if nt * 12 > max_binding or nv * 16 > max_binding:
        raise ValueError(
            f"scene too large: {nt} triangles / {nv} vertices; this adapter binds at most "
            f"{max_binding // 12} triangles and {max_binding // 16} vertices")
    pos = np.zeros((nm, 4), np.float32)
    nrm = np.zeros((nm, 4), np.float32)
    faces = np.zeros((nt, 3), np.uint32)
    vinst = np.zeros(nv, np.uint32)
    uvs = np.zeros((nm, 2), np.float32)
    has_colors = any(n.mesh.colors is not None for n in nodes)
    colors = np.ones((nm if has_colors else 1, 4), np.float32)
    rows, sources = [np.zeros((0, 4), np.uint32)], [np.zeros(0, layouts.TessVertex)]
    renumbered: dict[int, np.ndarray] = {}      # id(mesh) -> its faces in first-use numbering
    src = 0
    for i, (n, lv) in enumerate(zip(nodes, levels, strict=True)):
        m, w, mb = n.mesh, world_base[i], model_base[i]
        k = len(m.positions)
        if lv:
            if m.uvs is None:
                raise ValueError(f"node {n.name or '?'}: geometric displacement needs the mesh's uvs")
            r, f = tessellate(m.faces, lv, src, w)
            rows.append(r)
            source = np.zeros(k, layouts.TessVertex)
            source["p"] = np.concatenate([m.positions, m.uvs[:, :1]], 1)
            source["n"] = np.concatenate([m.normals, m.uvs[:, 1:]], 1)
            sources.append(source)
            faces[offsets[i]:offsets[i + 1]] = f
            vinst[w:w + len(r)] = i
            if m.colors is not None:
                colors[w:w + len(r)] = tessellated_colors(m.colors, m.faces, lv)
            src += k
            continue
        if id(m) not in renumbered:
            order, renumber = first_use_order(m.faces, k)
            renumbered[id(m)] = renumber[m.faces]
            pos[mb:mb + k, :3] = m.positions[order]
            nrm[mb:mb + k, :3] = m.normals[order]
            if m.uvs is not None:
                uvs[mb:mb + k] = m.uvs[order]
            if m.colors is not None:
                colors[mb:mb + k] = m.colors[order]
        faces[offsets[i]:offsets[i + 1]] = renumbered[id(m)] + w
        vinst[w:w + k] = i
    node_of = np.repeat([-1 if lv else i for i, lv in enumerate(levels)], counts)
    model_faces = faces.astype(np.int64) - np.repeat(mn.vertex_delta, counts)[:, None]
    arrays = {"positions": pos, "normals": nrm, "faces": faces, "vert_instance": vinst, "uvs": uvs,
              "colors": colors,
              "tess_rows": np.concatenate(rows), "tess_source": np.concatenate(sources),
              "tess_params": np.array([(0, gen_v, 0, 0)], layouts.TessParams),
              "clusters": cluster_bounds(pos[:, :3], model_faces, node_of)}
    return Geometry(nv, nt, gen_v, has_colors), arrays


def tessellated_colors(colors: np.ndarray, faces: np.ndarray, level: int) -> np.ndarray:
    """The vertex colours of a displaced mesh's generated vertices, in tessellate's order:
    each parent face's colours interpolated at its grid points (tessellation.pattern)."""
    ij, _ = pattern(level)
    w = np.stack([level - ij[:, 0] - ij[:, 1], ij[:, 0], ij[:, 1]], axis=1) / level      # (points, 3)
    return np.einsum("pk,tkc->tpc", w, colors[faces].astype(np.float64)).reshape(-1, 4).astype(np.float32)


def instance_key(mn: MeshNodes, models: list[np.ndarray]) -> tuple:
    """Equal for two frames whose instances buffer is the same."""
    return (tuple(np.asarray(m, np.float64).tobytes() for m in models), mn.material_of, tuple(mn.tri_offsets),
            mn.index, mn.levels, tuple(n.material.double_sided for n in mn.nodes), tuple(mn.vertex_delta))


def encode_instances(mn: MeshNodes, models: list[np.ndarray]) -> np.ndarray:
    """struct Instance per mesh node, after checking that each world transform is finite,
    invertible and affine."""
    for n, m in zip(mn.nodes, models, strict=True):
        if not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:3, :3])) < 1e-300:
            raise ValueError(f"node {n.name or '?'} has a non-finite or singular transform")
        if not np.allclose(m[3], (0, 0, 0, 1)):
            raise ValueError(f"node {n.name or '?'} has a projective transform; only affine ones are supported")
    cells = [max(lv, 1) ** 2 for lv in mn.levels]
    cone = [0.0 if lv or n.material.double_sided else similarity_scale(m)
            for n, m, lv in zip(mn.nodes, models, mn.levels, strict=True)]
    return pk.pack_instances(models, list(mn.material_of), mn.tri_offsets, list(mn.index), cells, cone,
                             mn.vertex_delta)


def scene_textures(mn: MeshNodes) -> list[Texture]:
    """The distinct textures of the frame's materials, in slot order."""
    return list({id(t): t for m in mn.materials for t in m.maps if t is not None}.values())


def shadow_maps(views: list[ShadowView]) -> tuple[ShadowMap, ...]:
    """Where each shadow view's map lives in the shadow_maps buffer (one after another)."""
    maps, offset = [], 0
    for v in views:
        maps.append(ShadowMap(v.camera.width, offset))
        offset += v.camera.width ** 2
    return tuple(maps)


def encode_frame(scene: Scene, camera: Camera, mn: MeshNodes, views: list[ShadowView], textures: list[Texture],
                 config: FrameConfig, small_dim: int) -> dict[str, np.ndarray]:
    """Per-frame arrays: the frame uniforms of the camera and the shadow views, their view
    volumes (cull_clusters), the chunks, materials, lights and shadow views."""
    camera.validate()   # its matrices may have been edited in place since it was made
    for n in mn.nodes:
        if n.mesh.uvs is None and n.material.uses_textures:
            raise ValueError(f"node {n.name or '?'}: its material has texture maps but the mesh has no uvs")
        # shade gives Gouraud pixels the interpolated vertex colours, after the per-pixel maps
        pixel_maps = [k for k in PIXEL_MAPS if getattr(n.material, k) is not None]
        if pixel_maps and n.material.shading == "gouraud":
            raise ValueError(f"node {n.name or '?'}: {', '.join(pixel_maps)} apply to flat and Phong shading, "
                             "not Gouraud (which lights the vertices); use shading='phong' or 'pbr' (geometric "
                             "displacement works in every mode)")

    def frame_words(cam: Camera, per_pixel: int = 1) -> np.ndarray:
        return pk.pack_frame(cam, scene.lights, scene.background, small_dim, config.record_capacity,
                             config.list_capacity, config.num_vertices, config.clip_capacity, per_pixel)

    arrays = {
        "frame": frame_words(camera, config.samples),
        "view_planes": np.concatenate([pk.pack_view_planes(c) for c in [camera] + [v.camera for v in views]]),
        "chunk": pk.pack_chunks(config.chunks),
        "materials": pk.pack_materials(list(mn.materials), {id(t): i for i, t in enumerate(textures)}),
        "lights": pk.pack_lights(scene.lights, views),
    }
    if config.samples > 1:
        arrays["sample_positions"] = samples.offsets(config.samples).astype(np.float32)
    if views:
        arrays["shadow_frames"] = np.concatenate([frame_words(v.camera) for v in views])
        arrays["shadow_views"] = pk.pack_shadow_views(views, [m.offset for m in config.shadows])
    return arrays
