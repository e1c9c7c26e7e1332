"""Scene description: meshes, materials, lights and a graph of nodes with transforms."""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .tessellation import MAX_LEVEL
from .texture import Texture

_versions = itertools.count(1)


def vertex_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-vertex normals: the average of the unit normals of the faces sharing each vertex."""
    p = positions.astype(np.float64)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    length = np.linalg.norm(fn, axis=1, keepdims=True)
    fn = np.divide(fn, length, out=np.zeros_like(fn), where=length > 0)
    n = np.zeros_like(p)
    for k in range(3):
        n += np.stack([np.bincount(faces[:, k], fn[:, j], len(p)) for j in range(3)], axis=1)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0).astype(np.float32)


class Mesh:
    """An indexed triangle mesh in model space. Faces wind counter-clockwise seen from the front.
    Build one with ``from_arrays``, ``from_trimesh`` or ``load`` (they validate the arrays)."""

    def __init__(self, positions: np.ndarray, faces: np.ndarray, normals: np.ndarray, uvs: np.ndarray | None):
        self.positions = positions
        self.faces = faces
        self.normals = normals
        self.uvs = uvs
        self.version = next(_versions)  # identifies the uploaded copy; bump on edits

    def touch(self) -> None:
        """Mark the arrays as edited so the renderer uploads them again."""
        self.version = next(_versions)

    @classmethod
    def from_arrays(cls, positions: ArrayLike, faces: ArrayLike, normals: ArrayLike | None = None,
                    uvs: ArrayLike | None = None) -> Mesh:
        """Build a mesh from (N, 3) positions, (M, 3) vertex indices, optional (N, 3) normals
        (averaged face normals when omitted) and optional (N, 2) texture coordinates."""
        p = np.asarray(positions, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"positions must have shape (N, 3), got {p.shape}")
        if not np.all(np.isfinite(p)):
            bad = np.flatnonzero(~np.all(np.isfinite(p), axis=1))
            raise ValueError(f"positions contain NaN or inf (vertices {bad[:5].tolist()}...)")
        f = np.asarray(faces)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must have shape (M, 3), got {f.shape}")
        if len(f) == 0 or len(p) == 0:
            raise ValueError("mesh is empty: it needs at least one vertex and one face")
        if not np.issubdtype(f.dtype, np.integer):
            if not np.all(np.mod(f, 1) == 0):
                raise ValueError("faces must hold integer vertex indices")
        f = f.astype(np.int64)
        if f.min() < 0 or f.max() >= len(p):
            raise ValueError(f"face indices must be in [0, {len(p) - 1}], found {f.min()}..{f.max()}")
        p32 = p.astype(np.float32)
        if not np.all(np.isfinite(p32)):
            raise ValueError("positions overflow float32")
        if normals is None:
            n = vertex_normals(p32, f)
        else:
            n = np.asarray(normals, dtype=np.float32)
            if n.shape != p.shape or not np.all(np.isfinite(n)):
                raise ValueError(f"normals must be finite with shape {p.shape}, got {n.shape}")
            if np.any(np.linalg.norm(n[np.unique(f)], axis=1) == 0):
                raise ValueError("normals of vertices used by faces must be non-zero")
        uv = None
        if uvs is not None:
            uv = np.asarray(uvs, dtype=np.float32)
            if uv.shape != (len(p), 2) or not np.all(np.isfinite(uv)):
                raise ValueError(f"uvs must be finite with shape ({len(p)}, 2)")
        return cls(p32, f.astype(np.uint32), n, uv)

    @classmethod
    def from_trimesh(cls, mesh, smooth: bool = True) -> Mesh:
        """Convert a ``trimesh.Trimesh`` (or a ``trimesh.Scene``, flattened). ``smooth=False``
        ignores the file's vertex normals and averages face normals instead."""
        import trimesh

        if isinstance(mesh, trimesh.Scene):
            geoms = [g for g in mesh.dump() if isinstance(g, trimesh.Trimesh)]
            if not geoms:
                raise ValueError("the trimesh scene holds no triangle meshes")
            mesh = trimesh.util.concatenate(geoms)
        if not isinstance(mesh, trimesh.Trimesh):
            raise TypeError(f"expected a trimesh.Trimesh, got {type(mesh).__name__}")
        normals = None
        if smooth and "vertex_normals" in mesh._cache.cache:
            normals = np.asarray(mesh.vertex_normals)
        uvs = getattr(getattr(mesh, "visual", None), "uv", None)
        return cls.from_arrays(mesh.vertices, mesh.faces, normals, uvs)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Mesh:
        """Load OBJ, PLY, STL, GLB, ... through trimesh."""
        import trimesh

        if not os.path.isfile(path):
            raise FileNotFoundError(f"mesh file not found: {path}")
        try:
            loaded = trimesh.load(path, process=False)
        except Exception as exc:
            raise ValueError(f"could not read mesh {path}: {exc}") from exc
        return cls.from_trimesh(loaded)

    @property
    def num_triangles(self) -> int:
        return len(self.faces)


Shading = Literal["flat", "gouraud", "phong"]
SHADING_MODES = ("flat", "gouraud", "phong")


@dataclass
class Relief:
    """Relief mapping of a material (in shade, per pixel): the height field ``map`` (its red
    channel; ``1 - red`` is the depth below the surface, ``depth`` world units at depth 1) is
    ray-marched with ``linear_steps`` of linear search then ``binary_steps`` of binary search,
    and the relief darkens where it blocks a light (``shadow_steps`` towards each light,
    0 = off). The silhouette and the depth output stay the flat surface's."""

    map: Texture
    depth: float = 0.05
    linear_steps: int = 24
    binary_steps: int = 8
    shadow_steps: int = 16

    def __post_init__(self) -> None:
        if not isinstance(self.map, Texture):
            raise TypeError("Relief.map must be a wgraster.Texture")
        if not (np.isfinite(self.depth) and self.depth >= 0):
            raise ValueError("relief depth must be finite and >= 0")
        if not (1 <= self.linear_steps <= 256 and 0 <= self.binary_steps <= 32 and 0 <= self.shadow_steps <= 256):
            raise ValueError("relief steps out of range (linear 1..256, binary 0..32, shadow 0..256)")


@dataclass
class Displacement:
    """Geometric displacement of a material (the tessellate pass, before visibility): every
    face is tessellated into ``tessellation``^2 triangles whose vertices move out along the
    normal by ``scale * red`` of ``map`` (model units): true silhouettes, depth and shadows
    of the displaced shape."""

    map: Texture
    scale: float = 0.05
    tessellation: int = 16

    def __post_init__(self) -> None:
        if not isinstance(self.map, Texture):
            raise TypeError("Displacement.map must be a wgraster.Texture")
        if not (np.isfinite(self.scale) and self.scale >= 0):
            raise ValueError("displacement scale must be finite and >= 0")
        if not 1 <= self.tessellation <= MAX_LEVEL:
            raise ValueError(f"tessellation (segments per edge) must be in 1..{MAX_LEVEL}")


@dataclass
class Material:
    """The illumination model of K. Bouatouch's course (Basic Computer Graphics) per surface, in linear RGB:
    ``I = I_E + K_A I_AL + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i`` with ``K_A = ka * color``,
    ``K_D = kd * color``, ``K_S = ks * specular``, ``n = shininess``, ``I_E = emission``.

    ``double_sided=False`` culls back faces; ``True`` draws and lights them from their own side.

    Surface detail (needs the mesh's uvs; used by flat and Phong shading): ``texture``
    scales the diffuse colour (classical texturing, sRGB texture); ``specular_map`` scales
    ``ks`` by its red channel; ``bump_map`` perturbs the normal by Blinn's formula with height
    ``bump_strength * red`` (world units); ``normal_map`` is a tangent-space normal map;
    ``relief`` (a ``Relief``) ray-marches a height field per pixel; ``displacement`` (a
    ``Displacement``) instead tessellates the mesh and moves its vertices. A material takes
    one of the two at most.
    """

    color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    ka: float = 0.1
    kd: float = 0.7
    ks: float = 0.3
    shininess: float = 32.0
    shading: Shading = "phong"
    specular: tuple[float, float, float] = (1.0, 1.0, 1.0)
    emission: tuple[float, float, float] = (0.0, 0.0, 0.0)
    double_sided: bool = False
    texture: Texture | None = None
    specular_map: Texture | None = None
    bump_map: Texture | None = None
    bump_strength: float = 0.05
    normal_map: Texture | None = None
    relief: Relief | None = None
    displacement: Displacement | None = None

    @property
    def maps(self) -> tuple[Texture | None, ...]:
        """The texture slots, in the order the shader packs them (the last: the relief or
        displacement height map)."""
        height = self.relief if self.relief is not None else self.displacement
        return (self.texture, self.specular_map, self.bump_map, self.normal_map,
                height.map if height is not None else None)

    @property
    def uses_textures(self) -> bool:
        return any(t is not None for t in self.maps)

    def __post_init__(self) -> None:
        for name in ("texture", "specular_map", "bump_map", "normal_map"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), Texture):
                raise TypeError(f"{name} must be a wgraster.Texture")
        if self.relief is not None and not isinstance(self.relief, Relief):
            raise TypeError("relief must be a wgraster.Relief")
        if self.displacement is not None and not isinstance(self.displacement, Displacement):
            raise TypeError("displacement must be a wgraster.Displacement")
        if self.relief is not None and self.displacement is not None:
            raise ValueError("a material takes relief or displacement, not both (they share one height-map slot)")
        if not np.isfinite(self.bump_strength):
            raise ValueError("bump_strength must be finite")
        if self.shading not in SHADING_MODES:
            raise ValueError(f"shading must be one of {SHADING_MODES}, got {self.shading!r}")
        for name in ("color", "specular", "emission"):
            v = np.asarray(getattr(self, name), dtype=np.float64)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be three finite numbers")
        for name in ("ka", "kd", "ks", "shininess"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) < 0:
                raise ValueError(f"{name} must be a finite number >= 0")


def _unit(v: ArrayLike, what: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) == 0:
        raise ValueError(f"{what} must be a finite non-zero 3-vector")
    return tuple(a / np.linalg.norm(a))


@dataclass
class Shadow:
    """Shadow-map settings of a light. ``resolution``: texels per side of each map (a point
    light has six); ``pcf``: percentage-closer filter width in texels (1 = hard shadows);
    ``normal_offset`` and ``light_offset``: how far, in texels, a lookup is moved off the
    surface along its normal and towards the light (against acne; small enough that contact
    shadows stay attached)."""

    resolution: int = 1024
    pcf: int = 3
    normal_offset: float = 1.0
    light_offset: float = 1.5

    def __post_init__(self) -> None:
        if not (16 <= self.resolution <= 8192 and self.resolution % 16 == 0):
            raise ValueError("shadow resolution must be a multiple of 16 in 16..8192")
        if not (1 <= self.pcf <= 15):
            raise ValueError("pcf kernel width must be in 1..15")
        if not (np.isfinite(self.normal_offset) and np.isfinite(self.light_offset)):
            raise ValueError("shadow offsets must be finite")


def _shadow(value: bool | Shadow | None) -> Shadow | None:
    if value is True:
        return Shadow()
    if value is False or value is None:
        return None
    if not isinstance(value, Shadow):
        raise TypeError("shadow must be True, False or a wgraster.Shadow")
    return value


@dataclass
class AmbientLight:
    """Constant light ``I_AL = color * intensity`` reaching every point."""

    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0


@dataclass
class DirectionalLight:
    """Light travelling along ``direction`` (towards the scene), as from the sun."""

    direction: tuple[float, float, float] = (0.0, -1.0, 0.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    shadow: bool | Shadow = False

    def __post_init__(self) -> None:
        self.direction = _unit(self.direction, "direction")
        self.shadow = _shadow(self.shadow)


@dataclass
class PointLight:
    """Light emitted in all directions from ``position``; ``falloff=True`` divides by d^2."""

    position: tuple[float, float, float] = (0.0, 5.0, 0.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    falloff: bool = True
    shadow: bool | Shadow = False

    def __post_init__(self) -> None:
        self.shadow = _shadow(self.shadow)


@dataclass
class SpotLight:
    """A point light restricted to a cone around ``direction``: full intensity within
    ``inner_angle`` of the axis, none beyond ``outer_angle`` (degrees, half-angles), a smooth
    step between, times ``cos(angle)^exponent``."""

    position: tuple[float, float, float] = (0.0, 5.0, 0.0)
    direction: tuple[float, float, float] = (0.0, -1.0, 0.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    inner_angle: float = 20.0
    outer_angle: float = 30.0
    exponent: float = 0.0
    falloff: bool = True
    shadow: bool | Shadow = False

    def __post_init__(self) -> None:
        self.direction = _unit(self.direction, "direction")
        self.shadow = _shadow(self.shadow)
        if not (0 <= self.inner_angle <= self.outer_angle < 90):
            raise ValueError("need 0 <= inner_angle <= outer_angle < 90 degrees")


@dataclass
class AreaLight:
    """A one-sided emitting rectangle or disc centred at ``position`` and facing
    ``direction``, with radiance ``color * intensity``: the course's area light, "capable of
    generating soft shadows". ``size`` is the disc's diameter, or the rectangle's
    (width, height) with width along ``tangent`` (any vector not parallel to ``direction``).
    Shading samples the emitter on a stratified ``samples`` x ``samples`` grid; with
    ``shadow`` its shadow map (from the centre) is filtered by percentage-closer soft shadows,
    so the penumbra widens with the occluder-receiver distance."""

    position: tuple[float, float, float] = (0.0, 5.0, 0.0)
    direction: tuple[float, float, float] = (0.0, -1.0, 0.0)
    shape: Literal["rect", "disc"] = "rect"
    size: float | tuple[float, float] = 1.0
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    samples: int = 8
    tangent: tuple[float, float, float] = (1.0, 0.0, 0.0)
    shadow: bool | Shadow = False

    def __post_init__(self) -> None:
        self.direction = _unit(self.direction, "direction")
        if self.shape not in ("rect", "disc"):
            raise ValueError("shape must be 'rect' or 'disc'")
        size = np.asarray(self.size, dtype=np.float64).reshape(-1)
        if self.shape == "disc" and size.size != 1:
            raise ValueError("a disc light's size is one number (its diameter)")
        size = np.broadcast_to(size, (2,))
        if not np.all(np.isfinite(size) & (size > 0)):
            raise ValueError("area light size must be positive")
        self.size = tuple(size) if self.shape == "rect" else float(size[0])
        t = np.asarray(self.tangent, dtype=np.float64)
        t = t - np.dot(t, self.direction) * np.asarray(self.direction)
        if np.linalg.norm(t) < 1e-9:
            raise ValueError("tangent must not be parallel to direction")
        self.tangent = _unit(t, "tangent")
        if int(self.samples) != self.samples or not 1 <= self.samples <= 32:
            raise ValueError("samples (per side) must be a whole number in 1..32")
        self.samples = int(self.samples)
        self.shadow = _shadow(self.shadow)

    @property
    def area(self) -> float:
        return float(np.prod(self.size)) if self.shape == "rect" else float(np.pi * self.size ** 2 / 4)


Light = AmbientLight | DirectionalLight | PointLight | SpotLight | AreaLight
LIGHT_TYPES = (AmbientLight, DirectionalLight, PointLight, SpotLight, AreaLight)


def direct_lights(lights: Iterable[Light]) -> list[Light]:
    """The lights that shading loops over, in scene order (ambient ones are summed into one
    term instead): the rows of the lights buffer, which shadow views refer to by index."""
    return [light for light in lights if not isinstance(light, AmbientLight)]


@dataclass(eq=False)
class Node:
    """A scene-graph node: a local transform relative to its parent, optionally a mesh."""

    mesh: Mesh | None = None
    material: Material = field(default_factory=Material)
    transform: np.ndarray = field(default_factory=lambda: np.eye(4))
    parent: Node | None = None
    name: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.transform, dtype=np.float64)
        if t.shape != (4, 4) or not np.all(np.isfinite(t)):
            raise ValueError("a node transform must be a finite 4x4 matrix")
        self.transform = t

    def world_transform(self) -> np.ndarray:
        """This node's transform composed with all its ancestors' (parent @ child)."""
        m, node, seen = self.transform, self.parent, {id(self)}
        while node is not None:
            if id(node) in seen:
                raise ValueError("the scene graph has a cycle of parents")
            seen.add(id(node))
            m = node.transform @ m
            node = node.parent
        return m


class Scene:
    """Nodes and lights. ``background`` is straight-alpha sRGB RGBA in [0, 1]."""

    def __init__(self, background: ArrayLike = (0.0, 0.0, 0.0, 0.0)):
        self.nodes: list[Node] = []
        self.lights: list[Light] = []
        self.background = background
        # node -> (mesh version, world transform bytes, vertex min, vertex max): bounds()
        # runs every frame with shadow maps; a static node's vertices are transformed once
        self._vertex_bounds: dict[int, tuple] = {}

    @property
    def background(self) -> tuple[float, float, float, float]:
        return self._background

    @background.setter
    def background(self, value: ArrayLike) -> None:
        bg = np.asarray(value, dtype=np.float64).reshape(-1)
        if bg.shape == (3,):
            bg = np.append(bg, 1.0)
        if bg.shape != (4,) or not np.all((bg >= 0) & (bg <= 1)):
            raise ValueError("background must be 3 or 4 numbers in [0, 1]")
        self._background = tuple(bg)

    def add(self, item: Mesh | Light | Node, material: Material | None = None,
            transform: ArrayLike | None = None, parent: Node | None = None, name: str = ""):
        """Add a mesh (returns its Node), a light (returns it) or an existing Node.

        ``parent`` makes the new node's transform relative to that node's.
        """
        if isinstance(item, LIGHT_TYPES):
            self.lights.append(item)
            return item
        if isinstance(item, Node):
            node = item
        elif isinstance(item, Mesh):
            node = Node(item, material or Material(),
                        np.eye(4) if transform is None else transform, parent, name)
        else:
            raise TypeError(f"cannot add {type(item).__name__} to a scene")
        if node.parent is not None and node.parent not in self.nodes:
            raise ValueError("a node's parent must be added to the scene first")
        self.nodes.append(node)
        return node

    def group(self, transform: ArrayLike | None = None, parent: Node | None = None,
              name: str = "") -> Node:
        """Add an empty node that other nodes can use as their parent."""
        return self.add(Node(None, transform=np.eye(4) if transform is None else transform,
                             parent=parent, name=name))

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """A sphere around all meshes: the centre of ``bounds()`` and the distance from it to
        the farthest vertex (plus the largest geometric displacement). For framing a camera
        (``Camera.framing``); not cached, it visits every vertex."""
        lo, hi = self.bounds()
        if not np.all(np.isfinite(lo)):
            raise ValueError("the scene has no mesh to frame")
        centre = (lo + hi) / 2
        radius = 0.0
        for node in self.nodes:
            if node.mesh is not None:
                m = node.world_transform()
                p = self._world_positions(node, m)
                radius = max(radius, float(np.linalg.norm(p - centre, axis=1).max()) + self._pad(node, m))
        return centre, max(radius, 1e-6)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of all meshes (grown by the largest displacement of
        geometrically displaced ones)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for node in self.nodes:
            if node.mesh is None:
                continue
            m = node.world_transform()
            key = (node.mesh.version, m.tobytes())
            cached = self._vertex_bounds.get(id(node))
            if cached is None or cached[0] != key:
                p = self._world_positions(node, m)
                cached = (key, p.min(0), p.max(0))
                self._vertex_bounds[id(node)] = cached
            pad = self._pad(node, m)
            lo, hi = np.minimum(lo, cached[1] - pad), np.maximum(hi, cached[2] + pad)
        return lo, hi

    @staticmethod
    def _world_positions(node: Node, m: np.ndarray) -> np.ndarray:
        """Node's mesh vertices under its world transform m (float64)."""
        return node.mesh.positions.astype(np.float64) @ m[:3, :3].T + m[:3, 3]

    @staticmethod
    def _pad(node: Node, m: np.ndarray) -> float:
        """How far geometric displacement can move node's vertices (world units)."""
        d = node.material.displacement
        return d.scale * float(np.linalg.norm(m[:3, :3], 2)) if d is not None else 0.0
