"""Scene description: meshes, materials, lights and a graph of nodes with transforms."""

from __future__ import annotations

import itertools
import math
import numbers
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .normals import vertex_normals
from .tessellation import MAX_LEVEL
from .texture import SRGB8_TABLE, Texture, srgb_to_linear

_versions = itertools.count(1)

# The readers behind Mesh.load, Mesh.from_trimesh, Scene.load and Scene.from_trimesh: they live
# in wgraster.assets, which builds objects of this module's types (so this module does not
# import it), and registers them here when the package is imported.
ASSET_READERS: dict[str, Callable] = {}

F32_MAX = float(np.finfo(np.float32).max)   # what reaches the GPU is float32: beyond this, inf
_UNIT_TOLERANCE = 8 * np.finfo(np.float64).eps


def _number(value, what: str, minimum: float | None = None) -> float:
    """``value`` as a float that float32 holds (and >= ``minimum``): TypeError when it is not a
    number, ValueError when it is out of range."""
    if type(value) is not float and type(value) is not int:    # (the fast path: every frame)
        if isinstance(value, np.ndarray) and value.shape == ():
            value = value[()]
        if not isinstance(value, numbers.Real):
            raise TypeError(f"{what} must be a number, got {value!r}")
    x = float(value)
    if not (abs(x) <= F32_MAX and (minimum is None or x >= minimum)):
        bound = "" if minimum is None else f" >= {minimum:g}"
        raise ValueError(f"{what} must be a finite number{bound} within float32 range, got {value!r}")
    return x


def _flat(value) -> tuple[float, ...]:
    """``value`` as a flat tuple of floats (empty when it does not convert). A float or a tuple
    of floats, the forms validation leaves, goes without numpy: it is checked at every frame."""
    if type(value) is float:
        return (value,)
    if type(value) is tuple and all(type(x) is float for x in value):
        return value
    try:
        return tuple(np.asarray(value, dtype=np.float64).reshape(-1).tolist())
    except (TypeError, ValueError):
        return ()


def _fraction(value, what: str) -> float:
    """``value`` as a float in [0, 1]."""
    x = _number(value, what)
    if not 0 <= x <= 1:
        raise ValueError(f"{what} must be in [0, 1], got {value!r}")
    return x


def _floats(value, what: str) -> tuple[float, float, float]:
    """``value`` as three floats that float32 holds."""
    a = _flat(value)
    if len(a) != 3 or not all(abs(x) <= F32_MAX for x in a):
        raise ValueError(f"{what} must be three finite numbers within float32 range, got {value!r}")
    return a


def _whole(value, lo: int, hi: int) -> int | None:
    """``value`` as an int when it is a whole number in lo..hi, else None."""
    try:
        i = int(value)
        return i if i == value and lo <= i <= hi else None
    except (TypeError, ValueError, OverflowError):
        return None


def _unit(v: ArrayLike, what: str) -> tuple[float, float, float]:
    """``v`` scaled to unit length. A vector already unit to float64 precision is kept bit for
    bit: validate() runs at every frame, and renormalising could move it by an ulp each time."""
    a = _flat(v)
    if len(a) != 3 or not all(math.isfinite(x) for x in a) or not any(a):
        raise ValueError(f"{what} must be a finite non-zero 3-vector")
    if abs(math.hypot(*a) - 1) <= _UNIT_TOLERANCE:
        return a
    u = np.array(a)
    n = np.linalg.norm(u)
    if not 0 < n < np.inf:          # the squares under- or overflow: scale first
        u = u / np.abs(u).max()
        n = np.linalg.norm(u)
    return tuple((u / n).tolist())


class _Checked:
    """Objects whose ``validate()`` runs when they are made and again at every render (the
    renderer re-validates every material, light, shadow, node and the camera), so that a
    field changed after construction fails with the error its constructor gives."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        raise NotImplementedError


def _check_positions(p: np.ndarray) -> None:
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3), got {p.shape}")
    ok = np.all(np.abs(p) <= F32_MAX, axis=1)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        raise ValueError(f"positions contain NaN or inf, or overflow float32 (vertices {bad[:5].tolist()}...)")


def _check_faces(f: np.ndarray, num_vertices: int) -> None:
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"faces must have shape (M, 3), got {f.shape}")
    if len(f) == 0 or num_vertices == 0:
        raise ValueError("mesh is empty: it needs at least one vertex and one face")
    if not np.issubdtype(f.dtype, np.integer):
        raise ValueError("faces must hold integer vertex indices")
    if f.min() < 0 or f.max() >= num_vertices:
        raise ValueError(f"face indices must be in [0, {num_vertices - 1}], found {f.min()}..{f.max()}")


def _check_normals(n: np.ndarray, shape: tuple[int, ...]) -> None:
    if n.shape != shape or not np.all(np.isfinite(n)):
        raise ValueError(f"normals must be finite with shape {shape}, got {n.shape}")


def _check_uvs(uv: np.ndarray | None, num_vertices: int) -> None:
    if uv is not None and (uv.shape != (num_vertices, 2) or not np.all(np.isfinite(uv))):
        raise ValueError(f"uvs must be finite with shape ({num_vertices}, 2)")


def _check_colors(c: np.ndarray | None, num_vertices: int) -> None:
    if c is None:
        return
    if c.dtype != np.float32 or c.shape != (num_vertices, 4):
        raise ValueError(f"mesh colors must be float32 with shape ({num_vertices}, 4), got {c.dtype} {c.shape}")
    if not np.all((c >= 0) & (c <= 1)):       # (NaN fails both)
        bad = np.flatnonzero(~np.all((c >= 0) & (c <= 1), axis=1))
        raise ValueError(f"mesh colors must be in [0, 1] (linear RGB(A)); vertices {bad[:5].tolist()} are not")


def srgb_colors(colors: ArrayLike) -> np.ndarray:
    """sRGB-encoded colours (uint8 0..255, as PLY files and trimesh's ``vertex_colors`` hold
    them, or floats in [0, 1]), (N, 3) or (N, 4), as the linear float32 (N, 4) RGBA that
    ``Mesh.from_arrays(colors=)`` takes. Bytes decode exactly as sRGB textures do; alpha is
    linear in either encoding (k / 255 for bytes)."""
    c = np.asarray(colors)
    if c.ndim != 2 or c.shape[1] not in (3, 4):
        raise ValueError(f"colors must have shape (N, 3) or (N, 4), got {c.shape}")
    out = np.ones((len(c), 4), np.float32)
    if c.dtype == np.uint8:
        out[:, :3] = SRGB8_TABLE[c[:, :3]]
        if c.shape[1] == 4:
            out[:, 3] = c[:, 3] / 255
        return out
    if not np.issubdtype(c.dtype, np.floating):
        raise ValueError(f"colors must be uint8 (0..255) or floats in [0, 1], got {c.dtype}")
    f = c.astype(np.float64)
    if not np.all((f >= 0) & (f <= 1)):
        raise ValueError("sRGB colours other than uint8 must be floats in [0, 1]")
    out[:, :3] = srgb_to_linear(f[:, :3])
    if c.shape[1] == 4:
        out[:, 3] = f[:, 3]
    return out


def _linear_colors(colors: ArrayLike, num_vertices: int) -> np.ndarray:
    """``Mesh.from_arrays``'s ``colors`` as float32 (N, 4), alpha 1 when only RGB is given."""
    c = np.asarray(colors)
    if c.ndim != 2 or c.shape != (num_vertices, c.shape[1]) or c.shape[1] not in (3, 4):
        raise ValueError(f"mesh colors must have shape ({num_vertices}, 3) or ({num_vertices}, 4), got {c.shape}")
    if not np.issubdtype(c.dtype, np.floating):
        raise ValueError(f"mesh colors must be linear floats in [0, 1], got {c.dtype} (for 8-bit or other "
                         "sRGB-encoded colours, as PLY files hold them, pass wgraster.srgb_colors(colors))")
    out = np.ones((num_vertices, 4), np.float32)
    out[:, :c.shape[1]] = c
    _check_colors(out, num_vertices)
    return out


class Mesh:
    """An indexed triangle mesh in model space. Faces wind counter-clockwise seen from the front.
    Build one with ``from_arrays``, ``from_trimesh`` or ``load`` (they validate the arrays)."""

    def __init__(self, positions: np.ndarray, faces: np.ndarray, normals: np.ndarray, uvs: np.ndarray | None,
                 colors: np.ndarray | None = None):
        self.positions = positions
        self.faces = faces
        self.normals = normals
        self.uvs = uvs
        self.colors = colors            # linear float32 RGBA per vertex, or None
        self.version = next(_versions)  # identifies the uploaded copy; bump on edits

    def touch(self) -> None:
        """Mark the arrays as edited so the renderer uploads them again."""
        self.version = next(_versions)

    def validate(self) -> None:
        """Check the arrays as ``from_arrays`` does (finite float32 positions, normals and uvs
        of the right shapes, faces of integers in range, float32 (N, 4) colours in [0, 1]); the
        renderer runs it whenever it uploads a mesh, so edits made in place (then ``touch()``)
        are checked too."""
        _check_positions(self.positions)
        _check_faces(self.faces, len(self.positions))
        _check_normals(self.normals, self.positions.shape)
        _check_uvs(self.uvs, len(self.positions))
        _check_colors(self.colors, len(self.positions))

    @classmethod
    def from_arrays(cls, positions: ArrayLike, faces: ArrayLike, normals: ArrayLike | None = None,
                    uvs: ArrayLike | None = None, colors: ArrayLike | None = None) -> Mesh:
        """Build a mesh from (N, 3) positions, (M, 3) vertex indices, optional (N, 3) normals
        (averaged face normals when omitted), optional (N, 2) texture coordinates and optional
        (N, 3) or (N, 4) vertex colours: linear RGB(A) floats in [0, 1], as glTF's COLOR_0,
        which multiply the material's colour (``srgb_colors`` converts 8-bit sRGB ones; alpha
        is rendered by "mask" and "blend" materials, ignored by opaque ones)."""
        p = np.asarray(positions, dtype=np.float64)
        _check_positions(p)
        f = np.asarray(faces)
        if f.ndim == 2 and not np.issubdtype(f.dtype, np.integer) and np.all(np.mod(f, 1) == 0):
            f = f.astype(np.int64)      # whole numbers stored as floats
        _check_faces(f, len(p))
        p32 = p.astype(np.float32)
        if normals is None:
            n = vertex_normals(p32, f)
        else:
            n = np.asarray(normals, dtype=np.float32)
            _check_normals(n, p.shape)
            if np.any(np.linalg.norm(n[np.unique(f)], axis=1) == 0):
                raise ValueError("normals of vertices used by faces must be non-zero")
        uv = None if uvs is None else np.asarray(uvs, dtype=np.float32)
        _check_uvs(uv, len(p))
        c = None if colors is None else _linear_colors(colors, len(p))
        return cls(p32, f.astype(np.uint32), n, uv, c)

    @classmethod
    def from_trimesh(cls, mesh, smooth: bool = True, crease_angle: float = 60.0) -> Mesh:
        """Convert a ``trimesh.Trimesh`` (or a ``trimesh.Scene`` holding one mesh instance,
        placed by its node; ``Scene.from_trimesh`` reads several), faces in the same order.
        Normals: those the trimesh mesh was given (a file's) when ``smooth``; else computed
        and split at edges sharper than ``crease_angle`` degrees, so that a box is a box and
        a sphere stays smooth; ``smooth=False`` gives faceted normals. Vertex colours become
        ``colors``; face colours split the vertices so that each face has its own. The
        material is not read (``Scene.from_trimesh`` reads it)."""
        return ASSET_READERS["single_mesh"](mesh, "trimesh scene", smooth=smooth, crease_angle=crease_angle)

    @classmethod
    def load(cls, path: str | os.PathLike, smooth: bool = True, crease_angle: float = 60.0) -> Mesh:
        """Load one mesh (its geometry, normals, uvs and colours; the normals a file stores
        are kept when ``smooth``) from OBJ, PLY, STL, glTF / GLB, ... through trimesh, as
        ``from_trimesh``. A file that holds several meshes, or one mesh placed several
        times, is refused: ``Scene.load`` reads it as a scene."""
        return ASSET_READERS["load_mesh"](path, smooth=smooth, crease_angle=crease_angle)

    @property
    def num_triangles(self) -> int:
        return len(self.faces)


Shading = Literal["flat", "gouraud", "phong", "pbr"]
SHADING_MODES = ("flat", "gouraud", "phong", "pbr")
AlphaMode = Literal["opaque", "mask", "blend"]
ALPHA_MODES = ("opaque", "mask", "blend")     # glTF's names; Material.alpha_mode on the GPU is the index


@dataclass
class Relief(_Checked):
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

    def validate(self) -> None:
        """Check (and normalise) the fields; run at construction and at every render."""
        if not isinstance(self.map, Texture):
            raise TypeError("Relief.map must be a wgraster.Texture")
        self.depth = _number(self.depth, "relief depth", 0)
        steps = (_whole(self.linear_steps, 1, 256), _whole(self.binary_steps, 0, 32), _whole(self.shadow_steps, 0, 256))
        if None in steps:
            raise ValueError("relief steps must be whole numbers in range (linear 1..256, binary 0..32, shadow 0..256)")
        self.linear_steps, self.binary_steps, self.shadow_steps = steps


@dataclass
class Displacement(_Checked):
    """Geometric displacement of a material (the tessellate pass, before visibility): every
    face is tessellated into ``tessellation``^2 triangles whose vertices move out along the
    normal by ``scale * red`` of ``map`` (model units): true silhouettes, depth and shadows
    of the displaced shape."""

    map: Texture
    scale: float = 0.05
    tessellation: int = 16

    def validate(self) -> None:
        """Check (and normalise) the fields; run at construction and at every render."""
        if not isinstance(self.map, Texture):
            raise TypeError("Displacement.map must be a wgraster.Texture")
        self.scale = _number(self.scale, "displacement scale", 0)
        level = _whole(self.tessellation, 1, MAX_LEVEL)
        if level is None:
            raise ValueError(f"tessellation (segments per edge) must be a whole number in 1..{MAX_LEVEL}")
        self.tessellation = level


@dataclass
class Material(_Checked):
    """How a surface reflects light, in linear RGB, by one of two models.

    ``shading="flat" | "gouraud" | "phong"``: the illumination model of K. Bouatouch's course
    (Basic Computer Graphics) ``I = I_E + K_A I_AL ao + sum_i [K_D (N.L_i) + K_S (V.R_i)^n] I_i``
    with ``K_A = ka * color``, ``K_D = kd * color``, ``K_S = ks * specular``, ``n = shininess``,
    ``I_E = emission``; ``metallic``, ``roughness`` and ``metallic_roughness_map`` are ignored.

    ``shading="pbr"``: the glTF 2.0 metallic-roughness BRDF (the specification's Appendix B),
    lit per pixel with interpolated normals: ``color`` is the base colour factor, ``metallic``
    and ``roughness`` (perceptual, alpha = roughness^2) are in [0, 1],
    ``I = I_E + c_diff I_AL ao + sum_i f(L_i, V) (N.L_i) I_i`` with
    ``c_diff = color (1 - metallic)``; ``ka``, ``kd``, ``ks``, ``shininess`` and ``specular``
    are ignored (docs/materials.md has the formulas and units).

    ``double_sided=False`` culls back faces; ``True`` draws and lights them from their own side.

    Surface detail (needs the mesh's uvs; used by flat, Phong and PBR shading): ``texture``
    scales the colour (the base-colour texture, sRGB); ``specular_map`` scales ``ks`` by its
    red channel; ``bump_map`` perturbs the normal by Blinn's formula with height
    ``bump_strength * red`` (world units); ``normal_map`` is a tangent-space normal map whose
    x and y are scaled by ``normal_scale`` before normalising (glTF's normalTexture.scale);
    ``metallic_roughness_map`` (linear; glTF's: green scales roughness, blue metallic; PBR
    only); ``emission_map`` scales ``emission`` (sRGB); ``occlusion_map`` (linear, red) scales
    the ambient term by ``1 + occlusion_strength * (red - 1)``; ``relief`` (a ``Relief``)
    ray-marches a height field per pixel; ``displacement`` (a ``Displacement``) instead
    tessellates the mesh and moves its vertices. A material takes one of the two at most.
    A mesh's vertex colours (``Mesh.colors``) multiply ``color`` in every mode.

    Transparency (glTF's alpha modes): a surface's alpha is ``opacity`` times the alpha of
    ``texture`` (where there is one) times the vertex colours' alpha. ``alpha_mode="opaque"``
    ignores it; ``"mask"`` keeps the pixels whose alpha is at least ``alpha_cutoff`` as opaque
    surface and drops the others (also in shadow maps: a cut-out casts a cut-out shadow);
    ``"blend"`` is transparency: every blended surface in front of the nearest opaque one is
    lit, sorted by depth per pixel and composited front to back (docs/transparency.md).
    Blended surfaces receive shadows and cast none. ``alpha_mode=None`` (the default) means
    ``"blend"`` when ``opacity < 1``, else ``"opaque"``.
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
    metallic: float = 0.0
    roughness: float = 0.5
    metallic_roughness_map: Texture | None = None
    emission_map: Texture | None = None
    occlusion_map: Texture | None = None
    occlusion_strength: float = 1.0
    normal_scale: float = 1.0
    opacity: float = 1.0
    alpha_mode: AlphaMode | None = None
    alpha_cutoff: float = 0.5

    @property
    def resolved_alpha_mode(self) -> AlphaMode:
        """``alpha_mode``, or for ``None`` ``"blend"`` when ``opacity < 1``, else ``"opaque"``."""
        if self.alpha_mode is not None:
            return self.alpha_mode
        return "blend" if self.opacity < 1 else "opaque"

    @property
    def maps(self) -> tuple[Texture | None, ...]:
        """The texture slots, in the order the shader packs them (``MAP_SLOTS``, then the
        relief or displacement height map)."""
        height = self.relief if self.relief is not None else self.displacement
        return tuple(getattr(self, name) for name in MAP_SLOTS) + (height.map if height is not None else None,)

    @property
    def uses_textures(self) -> bool:
        return any(t is not None for t in self.maps)

    def validate(self) -> None:
        """Check (and normalise: colours become tuples of floats) the fields, the relief's and
        the displacement's; run at construction and at every render."""
        for name in MAP_SLOTS:
            if getattr(self, name) is not None and not isinstance(getattr(self, name), Texture):
                raise TypeError(f"{name} must be a wgraster.Texture")
        if self.relief is not None and not isinstance(self.relief, Relief):
            raise TypeError("relief must be a wgraster.Relief")
        if self.displacement is not None and not isinstance(self.displacement, Displacement):
            raise TypeError("displacement must be a wgraster.Displacement")
        if self.relief is not None and self.displacement is not None:
            raise ValueError("a material takes relief or displacement, not both (they share one height-map slot)")
        for detail in (self.relief, self.displacement):
            if detail is not None:
                detail.validate()
        self.bump_strength = _number(self.bump_strength, "bump_strength")
        if not isinstance(self.shading, str) or self.shading not in SHADING_MODES:
            raise ValueError(f"shading must be one of {SHADING_MODES}, got {self.shading!r}")
        if len(_flat(self.color)) == 4:
            raise ValueError(f"color is RGB; give its alpha as opacity= (with alpha_mode='blend' or 'mask'), "
                             f"got {self.color!r}")
        self.color = _floats(self.color, "color")
        self.specular = _floats(self.specular, "specular")
        self.emission = _floats(self.emission, "emission")
        self.ka = _number(self.ka, "ka", 0)
        self.kd = _number(self.kd, "kd", 0)
        self.ks = _number(self.ks, "ks", 0)
        self.shininess = _number(self.shininess, "shininess", 0)
        self.metallic = _fraction(self.metallic, "metallic")
        self.roughness = _fraction(self.roughness, "roughness")
        self.occlusion_strength = _fraction(self.occlusion_strength, "occlusion_strength")
        self.normal_scale = _number(self.normal_scale, "normal_scale")
        self.opacity = _fraction(self.opacity, "opacity")
        self.alpha_cutoff = _fraction(self.alpha_cutoff, "alpha_cutoff")
        if self.alpha_mode is not None and (not isinstance(self.alpha_mode, str) or self.alpha_mode not in ALPHA_MODES):
            raise ValueError(f"alpha_mode must be one of {ALPHA_MODES} or None, got {self.alpha_mode!r}")


# Material's texture fields in the order of the shader's slots: Material.maps (diffuse colour,
# specular, bump, normal), then Material.maps2 (metallic-roughness, emission, occlusion).
MAP_SLOTS = ("texture", "specular_map", "bump_map", "normal_map", "metallic_roughness_map", "emission_map",
             "occlusion_map")


@dataclass
class Shadow(_Checked):
    """Shadow-map settings of a light. ``resolution``: texels per side of each map (a point
    light has six); ``pcf``: percentage-closer filter width in texels (1 = hard shadows);
    ``normal_offset`` and ``light_offset``: how far, in texels, a lookup is moved off the
    surface along its normal and towards the light (against acne; small enough that contact
    shadows stay attached)."""

    resolution: int = 1024
    pcf: int = 3
    normal_offset: float = 1.0
    light_offset: float = 1.5

    def validate(self) -> None:
        """Check (and normalise) the fields; run at construction and at every render."""
        resolution = _whole(self.resolution, 16, 8192)
        if resolution is None or resolution % 16:
            raise ValueError("shadow resolution must be a multiple of 16 in 16..8192")
        pcf = _whole(self.pcf, 1, 15)
        if pcf is None:
            raise ValueError("pcf kernel width must be a whole number in 1..15")
        self.resolution, self.pcf = resolution, pcf
        self.normal_offset = _number(self.normal_offset, "shadow normal_offset")
        self.light_offset = _number(self.light_offset, "shadow light_offset")


def _shadow(value: bool | Shadow | None) -> Shadow | None:
    """A light's ``shadow`` field as a validated Shadow, or None."""
    if value is True:
        return Shadow()
    if value is False or value is None:
        return None
    if not isinstance(value, Shadow):
        raise TypeError("shadow must be True, False or a wgraster.Shadow")
    value.validate()
    return value


def _check_emitter(light: Light) -> None:
    """The fields every light has: colour and intensity (and a shadow but for ambient ones)."""
    light.color = _floats(light.color, "light color")
    light.intensity = _number(light.intensity, "light intensity")
    if not isinstance(light, AmbientLight):
        light.shadow = _shadow(light.shadow)


@dataclass
class AmbientLight(_Checked):
    """Constant light ``I_AL = color * intensity`` reaching every point."""

    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0

    def validate(self) -> None:
        """Check (and normalise) the fields; run at construction and at every render."""
        _check_emitter(self)


@dataclass
class DirectionalLight(_Checked):
    """Light travelling along ``direction`` (towards the scene), as from the sun."""

    direction: tuple[float, float, float] = (0.0, -1.0, 0.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    shadow: bool | Shadow = False

    def validate(self) -> None:
        """Check (and normalise: ``direction`` becomes unit) the fields; run at construction
        and at every render."""
        self.direction = _unit(self.direction, "direction")
        _check_emitter(self)


@dataclass
class PointLight(_Checked):
    """Light emitted in all directions from ``position``; ``falloff=True`` divides by d^2."""

    position: tuple[float, float, float] = (0.0, 5.0, 0.0)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    falloff: bool = True
    shadow: bool | Shadow = False

    def validate(self) -> None:
        """Check (and normalise) the fields; run at construction and at every render."""
        self.position = _floats(self.position, "light position")
        _check_emitter(self)


@dataclass
class SpotLight(_Checked):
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

    def validate(self) -> None:
        """Check (and normalise: ``direction`` becomes unit) the fields; run at construction
        and at every render."""
        self.position = _floats(self.position, "light position")
        self.direction = _unit(self.direction, "direction")
        _check_emitter(self)
        self.inner_angle = _number(self.inner_angle, "inner_angle")
        self.outer_angle = _number(self.outer_angle, "outer_angle")
        if not (0 <= self.inner_angle <= self.outer_angle < 90):
            raise ValueError("need 0 <= inner_angle <= outer_angle < 90 degrees")
        self.exponent = _number(self.exponent, "spot exponent")


@dataclass
class AreaLight(_Checked):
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

    def validate(self) -> None:
        """Check (and normalise: ``direction`` and ``tangent`` become unit and orthogonal,
        ``size`` a float or a pair) the fields; run at construction and at every render."""
        self.position = _floats(self.position, "light position")
        self.direction = _unit(self.direction, "direction")
        if not isinstance(self.shape, str) or self.shape not in ("rect", "disc"):
            raise ValueError("shape must be 'rect' or 'disc'")
        size = _flat(self.size)
        if self.shape == "disc" and len(size) != 1:
            raise ValueError("a disc light's size is one number (its diameter)")
        if len(size) not in (1, 2) or not all(0 < x <= F32_MAX for x in size):
            raise ValueError("area light size must be positive: one or two numbers within float32 range, "
                             f"got {self.size!r}")
        self.size = size[0] if self.shape == "disc" else (size * 2)[:2]
        d, t = self.direction, _unit(self.tangent, "tangent")
        for _ in range(3):      # Gram-Schmidt until orthogonal to float64 precision (then kept)
            if abs(t[0] * d[0] + t[1] * d[1] + t[2] * d[2]) <= _UNIT_TOLERANCE:
                break
            t = np.asarray(t) - np.dot(t, d) * np.asarray(d)
            if np.linalg.norm(t) < 1e-9:
                raise ValueError("tangent must not be parallel to direction")
            t = _unit(t, "tangent")
        self.tangent = t
        samples = _whole(self.samples, 1, 32)
        if samples is None:
            raise ValueError("samples (per side) must be a whole number in 1..32")
        self.samples = samples
        _check_emitter(self)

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
class Node(_Checked):
    """A scene-graph node: a local transform relative to its parent, optionally a mesh."""

    mesh: Mesh | None = None
    material: Material = field(default_factory=Material)
    transform: np.ndarray = field(default_factory=lambda: np.eye(4))
    parent: Node | None = None
    name: str = ""

    def validate(self) -> None:
        """Check the fields (not the material's: materials are shared, ``Scene.validate``
        checks each once) and make ``transform`` a float64 array; run at construction and
        at every render."""
        if self.mesh is not None and not isinstance(self.mesh, Mesh):
            raise TypeError(f"a node's mesh must be a wgraster.Mesh or None, got {type(self.mesh).__name__}")
        if not isinstance(self.material, Material):
            raise TypeError(f"a node's material must be a wgraster.Material, got {type(self.material).__name__}")
        if self.parent is not None and not isinstance(self.parent, Node):
            raise TypeError(f"a node's parent must be a wgraster.Node or None, got {type(self.parent).__name__}")
        try:
            t = np.asarray(self.transform, dtype=np.float64)
        except (TypeError, ValueError):
            t = np.zeros(0)
        if t.shape != (4, 4):
            raise ValueError(f"node {self.name or '?'}: a node transform must be a 4x4 matrix, got shape {t.shape}")
        if not np.isfinite(t).all():
            raise ValueError(f"node {self.name or '?'} has a non-finite or singular transform")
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
        self.cameras: list = []     # wgraster.FileCamera: the cameras of a loaded file (Scene.load)
        self.up = np.array([0.0, 1.0, 0.0])     # the up axis for framing: a loaded file's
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

    @classmethod
    def load(cls, path: str | os.PathLike, *, shading: Shading | None = None, crease_angle: float = 60.0,
             up: ArrayLike | None = None) -> Scene:
        """A scene from an asset file (glTF / GLB, OBJ + MTL, PLY, STL, ... through trimesh):
        one node per node of the file's graph, with its name, parent and local transform
        (nodes that place no mesh are groups), meshes shared by the nodes that place the same
        geometry, the materials (glTF metallic-roughness as ``shading="pbr"``, OBJ/MTL as
        Phong; ``shading`` overrides the mode of every material, through ``phong_from_pbr``
        for PBR ones), vertex and face colours, and a glTF file's cameras (``cameras``) and
        KHR_lights_punctual lights (``lights``). Normals a file stores are kept; others are
        computed and split at edges sharper than ``crease_angle`` degrees. ``up`` is the
        file's up axis (``self.up``, for framing; glTF's is +y). What the file holds that is
        not read gets an ``AssetWarning`` naming it; unreadable files, missing textures and
        files with no triangles raise naming the file. docs/assets.md has the details."""
        return ASSET_READERS["load_scene"](path, shading=shading, crease_angle=crease_angle, up=up)

    @classmethod
    def from_trimesh(cls, scene, *, shading: Shading | None = None, crease_angle: float = 60.0) -> Scene:
        """A scene from a ``trimesh.Scene`` (or one ``trimesh.Trimesh``), as ``load`` reads a
        file's: nodes by the scene graph, shared geometry as one Mesh, PBR and simple
        materials, colours."""
        return ASSET_READERS["scene_from_trimesh"](scene, shading=shading, crease_angle=crease_angle)

    def node(self, name: str) -> Node:
        """The first node named ``name``; KeyError listing the names when there is none."""
        for node in self.nodes:
            if node.name == name:
                return node
        names = ", ".join(repr(n.name) for n in self.nodes if n.name)
        raise KeyError(f"no node named {name!r}; the scene's nodes are named {names or '(none)'}")

    def validate(self) -> None:
        """Run ``validate()`` on every light (and its shadow), node and mesh node's material:
        the renderer calls this at every render, so that objects changed since they were
        made fail with the errors their constructors give."""
        for light in self.lights:
            if not isinstance(light, LIGHT_TYPES):
                raise TypeError(f"scene.lights holds a {type(light).__name__}, not a light")
            light.validate()
        materials = {}
        for node in self.nodes:
            if not isinstance(node, Node):
                raise TypeError(f"scene.nodes holds a {type(node).__name__}, not a wgraster.Node")
            node.validate()
            if node.mesh is not None:
                materials[id(node.material)] = node.material
        for material in materials.values():
            material.validate()

    def group(self, transform: ArrayLike | None = None, parent: Node | None = None,
              name: str = "") -> Node:
        """Add an empty node that other nodes can use as their parent."""
        return self.add(Node(None, transform=np.eye(4) if transform is None else transform,
                             parent=parent, name=name))

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """A sphere around all meshes: the centre of ``bounds()`` and the distance from it to
        the farthest vertex (plus the largest geometric displacement), at least one float32
        step at the centre (finer, float32 world positions do not resolve). For framing a
        camera (``Camera.framing``) at any scale; not cached, it visits every vertex. A
        scene whose vertices all lie at one point has nothing to frame: ValueError."""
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
        if radius == 0:
            raise ValueError("the scene has nothing to frame: all its vertices lie at one point")
        return centre, max(radius, float(np.spacing(np.float32(np.abs(centre).max()))))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of all meshes (grown by the largest displacement of
        geometrically displaced ones)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        live = {}       # the cache keeps only the nodes still in the scene
        for node in self.nodes:
            if node.mesh is None:
                continue
            m = node.world_transform()
            key = (node.mesh.version, m.tobytes())
            cached = self._vertex_bounds.get(id(node))
            if cached is None or cached[0] != key:
                p = self._world_positions(node, m)
                cached = (key, p.min(0), p.max(0))
            live[id(node)] = cached
            pad = self._pad(node, m)
            lo, hi = np.minimum(lo, cached[1] - pad), np.maximum(hi, cached[2] + pad)
        self._vertex_bounds = live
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
