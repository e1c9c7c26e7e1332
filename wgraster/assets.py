"""Asset files as scenes: glTF / GLB, OBJ + MTL, PLY, STL, ... read through trimesh into
wgraster nodes (hierarchy, names, transforms, one Mesh per distinct geometry), materials,
vertex and face colours, and, from a glTF file's own JSON, its cameras, KHR_lights_punctual
lights and the features wgraster does not read (one AssetWarning each). docs/assets.md is the
user guide: what is read, the mapping tables and the units."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import re
import struct
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from .camera import Camera, check_size, look_at_matrix, orthographic_matrix, perspective_matrix
from .materials import phong_from_pbr
from .normals import FALLBACK_NORMAL, crease_split, weld
from .scene import ASSET_READERS, DirectionalLight, Light, Material, Mesh, PointLight, Scene, SpotLight, srgb_colors
from .texture import Texture


class AssetWarning(UserWarning):
    """Something in an asset file that wgraster does not read or cannot render as specified;
    the message names it and the file."""


def _warn(message: str) -> None:
    warnings.warn(message, AssetWarning, stacklevel=4)


GLTF_SUFFIXES = (".gltf", ".glb")
# glTF extensions read here (the others get a warning, or an error when the file requires them)
HANDLED_EXTENSIONS = frozenset({"KHR_lights_punctual", "KHR_materials_emissive_strength"})
# glTF primitive modes trimesh turns into geometry, in its order (points, lines, triangles, strips)
_TRIMESH_MODES = (0, 1, 4, 5)
_WRAPS = {10497: "repeat", 33071: "clamp", 33648: "mirror"}
_GLB_MAGIC, _GLB_JSON, _GLB_BIN = 0x46546C67, 0x4E4F534A, 0x004E4942


# ----------------------------------------------------------------------------- cameras


@dataclass
class FileCamera:
    """A camera stored in a file (glTF ``cameras``, placed by its node): ``camera(width,
    height)`` gives the wgraster Camera for an image size. ``world`` is the camera-to-world
    matrix (OpenGL axes, as glTF: looking down -z, y up); ``yfov`` is in radians; ``xmag``,
    ``ymag`` are an orthographic camera's half extents; ``zfar`` is None for glTF's infinite
    perspective, whose far plane is then ``far`` (set by the loader to twice the farthest
    distance from the camera to the scene's bounding sphere)."""

    name: str
    world: np.ndarray
    orthographic: bool
    znear: float
    zfar: float | None
    far: float
    yfov: float = 0.0
    aspect_ratio: float | None = None
    xmag: float = 1.0
    ymag: float = 1.0

    def default_size(self, height: int = 480) -> tuple[int, int]:
        """The image size of the file's aspect ratio (aspectRatio, or xmag / ymag) at ``height``."""
        aspect = (self.xmag / self.ymag) if self.orthographic else (self.aspect_ratio or 4 / 3)
        return max(1, round(height * aspect)), height

    def camera(self, width: int | None = None, height: int | None = None) -> Camera:
        """The wgraster Camera of this file camera for a ``width`` x ``height`` image (default:
        480 rows at the file's aspect ratio). The vertical extent (``yfov`` or ``ymag``) is
        kept and the horizontal one follows the image's aspect, as glTF viewers do."""
        if width is None or height is None:
            dw, dh = self.default_size(480 if height is None else height)
            width, height = width or dw, height or dh
        w, h = check_size(width, height)
        # the node's rotation and position (glTF forbids scale on camera nodes; it is dropped)
        r = self.world[:3, :3] / np.linalg.norm(self.world[:3, :3], axis=0)
        eye = self.world[:3, 3]
        view = look_at_matrix(eye, eye - r[:, 2], r[:, 1])
        far = self.zfar if self.zfar is not None else self.far
        if self.orthographic:
            proj = orthographic_matrix(self.ymag * w / h, self.ymag, self.znear, far)
            return Camera(view, proj, w, h, self.znear, far, orthographic=True)
        proj = perspective_matrix(math.degrees(self.yfov), w / h, self.znear, far)
        return Camera(view, proj, w, h, self.znear, far)


# ----------------------------------------------------------------------------- glTF JSON


def read_gltf_json(path: str) -> dict:
    """The JSON of a .gltf or .glb file (a GLB's chunks checked whole). Raises ValueError
    naming the file when it is truncated or not glTF 2.0."""
    with open(path, "rb") as f:
        data = f.read()
    try:
        if path.lower().endswith(".glb") or data[:4] == b"glTF":
            if len(data) < 20:
                raise ValueError("shorter than a GLB header")
            magic, version, length = struct.unpack_from("<III", data)
            if magic != _GLB_MAGIC:
                raise ValueError("not a GLB file (bad magic)")
            if version != 2:
                raise ValueError(f"GLB version {version}; only glTF 2.0 is supported")
            if length > len(data):
                raise ValueError(f"truncated: the header says {length} bytes, the file has {len(data)}")
            chunk_len, chunk_type = struct.unpack_from("<II", data, 12)
            if chunk_type != _GLB_JSON or 20 + chunk_len > length:
                raise ValueError("the JSON chunk is missing or truncated")
            header = json.loads(data[20:20 + chunk_len])
            at = 20 + chunk_len
            if at + 8 <= length and struct.unpack_from("<II", data, at)[1] == _GLB_BIN:
                if at + 8 + struct.unpack_from("<I", data, at)[0] > length:
                    raise ValueError("the binary chunk is truncated")
        else:
            header = json.loads(data)
    except (ValueError, UnicodeDecodeError, struct.error) as exc:
        raise ValueError(f"{path}: not a readable glTF 2.0 file: {exc}") from None
    if not isinstance(header, dict) or not str(header.get("asset", {}).get("version", "")).startswith("2"):
        raise ValueError(f"{path}: not a glTF 2.0 file (asset.version must be 2.x)")
    return header


def _node_local(node: dict) -> np.ndarray:
    """A glTF node's local matrix: ``matrix`` (column-major), or T * R * S."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    m = np.eye(4)
    x, y, z, w = node.get("rotation", (0.0, 0.0, 0.0, 1.0))
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, :3] *= np.asarray(node.get("scale", (1.0, 1.0, 1.0)))[None, :]
    m[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return m


def gltf_world_transforms(header: dict) -> Iterator[tuple[int, np.ndarray]]:
    """(node index, world matrix) of every node of the file's default scene, parents first."""
    nodes = header.get("nodes", [])
    scenes = header.get("scenes", [])
    roots = scenes[header.get("scene", 0)].get("nodes", []) if scenes else range(len(nodes))
    stack = [(i, np.eye(4)) for i in reversed(list(roots))]
    seen = set()
    while stack:
        i, parent = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        world = parent @ _node_local(nodes[i])
        yield i, world
        stack.extend((c, world) for c in reversed(nodes[i].get("children", [])))


def _unit_or(v: np.ndarray, fallback: tuple[float, float, float]) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.asarray(fallback)


def gltf_lights_and_cameras(header: dict, path: str) -> tuple[list[Light], list[tuple[str, dict, np.ndarray]]]:
    """The KHR_lights_punctual lights, placed by their nodes (glTF units: see docs/assets.md),
    and (name, glTF camera, world matrix) of every camera node, in node order."""
    defs = header.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    cams = header.get("cameras", [])
    lights: list[Light] = []
    cameras = []
    nodes = header.get("nodes", [])
    for i, world in sorted(gltf_world_transforms(header), key=lambda t: t[0]):
        node = nodes[i]
        if "camera" in node:
            cameras.append((node.get("name") or f"camera {node['camera']}", cams[node["camera"]], world))
        ref = node.get("extensions", {}).get("KHR_lights_punctual")
        if ref is None:
            continue
        d = defs[ref["light"]]
        name = d.get("name") or node.get("name") or f"light {ref['light']}"
        color, intensity = tuple(d.get("color", (1.0, 1.0, 1.0))), float(d.get("intensity", 1.0))
        position = world[:3, 3]
        direction = _unit_or(world[:3, :3] @ (0.0, 0.0, -1.0), (0.0, 0.0, -1.0))
        if "range" in d:
            _warn(f"{path}: light {name!r} has range {d['range']:g}; wgraster lights have no range "
                  "cutoff (they fall off as 1/d^2 without end)")
        kind = d.get("type")
        if kind == "directional":
            lights.append(DirectionalLight(direction=direction, color=color, intensity=intensity))
        elif kind == "point":
            lights.append(PointLight(position=position, color=color, intensity=intensity))
        elif kind == "spot":
            spot = d.get("spot", {})
            inner = math.degrees(spot.get("innerConeAngle", 0.0))
            outer = math.degrees(spot.get("outerConeAngle", math.pi / 4))
            if outer >= 90:
                _warn(f"{path}: spot light {name!r} has an outer cone of {outer:g} degrees; "
                      "wgraster spot cones stop short of 90 degrees: 89.9 is used")
                outer, inner = 89.9, min(inner, 89.9)
            lights.append(SpotLight(position=position, direction=direction, color=color, intensity=intensity,
                                    inner_angle=inner, outer_angle=outer))
        else:
            _warn(f"{path}: light {name!r} of type {kind!r} is not a KHR_lights_punctual type; skipped")
    return lights, cameras


def _texture_infos(material: dict) -> Iterator[tuple[str, dict]]:
    """(slot name, textureInfo) of a glTF material's textures."""
    pbr = material.get("pbrMetallicRoughness", {})
    for slot in ("baseColorTexture", "metallicRoughnessTexture"):
        if slot in pbr:
            yield slot, pbr[slot]
    for slot in ("normalTexture", "occlusionTexture", "emissiveTexture"):
        if slot in material:
            yield slot, material[slot]


def _check_gltf(header: dict, path: str) -> None:
    """Refuse what cannot be loaded (a required extension wgraster does not read, a missing
    buffer or image file) and warn, once each, about what is not read."""
    base = os.path.dirname(os.path.abspath(path))
    for kind in ("buffers", "images"):
        for i, item in enumerate(header.get(kind, [])):
            uri = item.get("uri")
            if uri and not uri.startswith("data:"):
                from urllib.parse import unquote

                full = os.path.join(base, unquote(uri))
                if not os.path.isfile(full):
                    what = "buffer" if kind == "buffers" else "texture image"
                    raise FileNotFoundError(f"{path}: {what} {uri} (#{i}) not found at {full}")
    required = set(header.get("extensionsRequired", [])) - HANDLED_EXTENSIONS
    if required:
        raise ValueError(f"{path} requires glTF extensions wgraster does not read: {', '.join(sorted(required))}")
    for name in sorted(set(header.get("extensionsUsed", [])) - HANDLED_EXTENSIONS):
        if name == "KHR_texture_transform":
            _warn(f"{path}: texture transforms (KHR_texture_transform) are not applied: textures use the uvs as stored")
        else:
            _warn(f"{path}: glTF extension {name} is not supported; ignored")
    if header.get("animations"):
        _warn(f"{path}: {len(header['animations'])} animation(s) are not played: the scene is loaded at rest")
    if header.get("skins"):
        _warn(f"{path}: {len(header['skins'])} skin(s) are not applied: skinned meshes are loaded in their bind pose")
    if len(header.get("scenes", [])) > 1:
        _warn(f"{path}: holds {len(header['scenes'])} scenes; only scene {header.get('scene', 0)} is loaded")
    morphs, uv_sets, other_modes = [], [], []
    for i, mesh in enumerate(header.get("meshes", [])):
        name = mesh.get("name") or f"mesh {i}"
        for p in mesh.get("primitives", []):
            if p.get("targets"):
                morphs.append(name)
            if any(a.startswith("TEXCOORD_") and a != "TEXCOORD_0" for a in p.get("attributes", {})):
                uv_sets.append(name)
            if p.get("mode", 4) not in _TRIMESH_MODES:
                other_modes.append(name)
    second_uv = [f"{m.get('name') or f'material {i}'} ({slot})" for i, m in enumerate(header.get("materials", []))
                 for slot, info in _texture_infos(m) if info.get("texCoord", 0) != 0]
    for what, names in (("morph targets (not applied) in meshes", morphs),
                        ("second uv sets (TEXCOORD_1 and up; not read) in meshes", uv_sets),
                        ("textures on a second uv set (read with TEXCOORD_0 instead) in materials", second_uv),
                        ("line loops, line strips and triangle fans (not read) in meshes", other_modes)):
        if names:
            _warn(f"{path}: {what} {', '.join(dict.fromkeys(names))}")
    samplers = header.get("samplers", [])
    odd = [i for i, s in enumerate(samplers) if s.get("wrapS", 10497) != s.get("wrapT", 10497)]
    if odd:
        _warn(f"{path}: samplers {odd} wrap u and v differently; wgraster textures take one mode (wrapS is used)")


def _gltf_primitives(header: dict) -> list[tuple[int, dict]]:
    """(material index or -1, primitive) of each primitive in the order trimesh makes its
    geometries (mesh by mesh, skipping the modes it does not read)."""
    return [(p.get("material", -1), p) for m in header.get("meshes", []) for p in m.get("primitives", [])
            if p.get("mode", 4) in _TRIMESH_MODES]


# ----------------------------------------------------------------------------- materials


def _image_array(image) -> np.ndarray:
    """A PIL image as an (H, W, C) uint8 array (row 0 = top)."""
    if image.mode not in ("L", "LA", "RGB", "RGBA"):
        image = image.convert("RGBA")
    return np.asarray(image)


@dataclass
class _Textures:
    """Texture objects made once per (image, colour space, sampler)."""

    made: dict = field(default_factory=dict)

    def get(self, image, what: str, srgb: bool, wrap: str = "repeat", filter: str = "trilinear") -> Texture:
        """The Texture of a PIL ``image``; ``what`` names it in errors."""
        key = (id(image), srgb, wrap, filter)
        if key not in self.made:
            self.made[key] = (image, _texture(lambda: _image_array(image), what, srgb=srgb, wrap=wrap, filter=filter))
        return self.made[key][1]


def _texture(source, what: str, **options) -> Texture:
    """``Texture(source(), **options)``, its errors naming ``what`` (the file and the slot)."""
    try:
        return Texture(source(), **options)
    except (ValueError, OSError) as exc:
        raise ValueError(f"{what}: {exc}") from None


def _sampler(header: dict | None, info: dict | None) -> tuple[str, str]:
    """(wrap, filter) of a glTF textureInfo's sampler; glTF's defaults are repeat, mipmapped."""
    if header is None or info is None:
        return "repeat", "trilinear"
    texture = header.get("textures", [])[info["index"]]
    s = header.get("samplers", [])[texture["sampler"]] if "sampler" in texture else {}
    wrap = _WRAPS.get(s.get("wrapS", 10497), "repeat")
    min_filter = s.get("minFilter", 9987)
    filt = "nearest" if s.get("magFilter") == 9728 and min_filter in (9728, 9984) else \
        "bilinear" if min_filter in (9728, 9729) else "trilinear"
    return wrap, filt


_GLTF_ALPHA_MODES = {"OPAQUE": "opaque", "MASK": "mask", "BLEND": "blend"}


def _gltf_alpha(base, alpha_mode, cutoff, name: str, path: str) -> dict:
    """The Material fields ``opacity``, ``alpha_mode``, ``alpha_cutoff`` of a glTF material:
    opacity = baseColorFactor's alpha, alpha_mode = alphaMode in lower case (set also for
    OPAQUE, where glTF ignores alpha), alpha_cutoff = alphaCutoff (glTF's default 0.5; a MASK
    cutoff above 1, which drops every pixel, is read as opacity 0 with cutoff 1, warned). An
    alphaMode glTF does not define is warned about and renders opaque."""
    opacity = base[3] if len(base) > 3 else 1.0
    if not (_real(opacity) and 0 <= opacity <= 1):
        raise ValueError(f"{path}: material {name!r} has a baseColorFactor alpha of {opacity!r}; glTF's is in [0, 1]")
    if not (_real(cutoff) and cutoff >= 0):
        raise ValueError(f"{path}: material {name!r} has alphaCutoff {cutoff!r}; glTF's is a number, at least 0")
    mode = _GLTF_ALPHA_MODES.get(alpha_mode) if isinstance(alpha_mode, str) else None
    if mode is None:
        _warn(f"{path}: material {name!r} has alphaMode {alpha_mode!r}, not one of glTF's OPAQUE, MASK, BLEND: "
              "it renders opaque")
        mode = "opaque"
    if cutoff > 1:     # glTF: a MASK material cut above 1 is all dropped (other modes ignore the cutoff)
        if mode == "mask":
            _warn(f"{path}: material {name!r} has alphaCutoff {cutoff:g}, above 1: every pixel is dropped "
                  "(read as opacity 0, alpha_cutoff 1)")
            opacity = 0.0
        cutoff = 1.0
    return {"opacity": float(opacity), "alpha_mode": mode, "alpha_cutoff": float(cutoff)}


def _real(x) -> bool:
    """Whether ``x`` is a real number (not a bool, a string, a list or None)."""
    return isinstance(x, int | float | np.floating | np.integer) and not isinstance(x, bool)


def pbr_fields(tm_material, gltf: dict | None, header: dict | None, textures: _Textures, path: str) -> dict:
    """The wgraster Material fields (shading "pbr") of a glTF metallic-roughness material:
    factors from the file's JSON ``gltf`` when given (trimesh rounds colours to bytes), else
    from the trimesh PBRMaterial; images from trimesh's material."""
    name = getattr(tm_material, "name", None) or (gltf or {}).get("name") or "unnamed"
    if gltf is not None:
        pbr = gltf.get("pbrMetallicRoughness", {})
        base = list(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0)))
        metallic, roughness = pbr.get("metallicFactor", 1.0), pbr.get("roughnessFactor", 1.0)
        emission = np.asarray(gltf.get("emissiveFactor", (0.0, 0.0, 0.0)), dtype=np.float64)
        emission *= gltf.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        alpha_mode, cutoff = gltf.get("alphaMode", "OPAQUE"), gltf.get("alphaCutoff", 0.5)
        double_sided = bool(gltf.get("doubleSided", False))
        infos = dict(_texture_infos(gltf))
    else:
        base = (list(np.asarray(tm_material.baseColorFactor) / 255.0) if tm_material.baseColorFactor is not None
                else [1.0, 1.0, 1.0, 1.0])
        metallic = tm_material.metallicFactor if tm_material.metallicFactor is not None else 1.0
        roughness = tm_material.roughnessFactor if tm_material.roughnessFactor is not None else 1.0
        emission = np.asarray(tm_material.emissiveFactor if tm_material.emissiveFactor is not None else (0, 0, 0),
                              dtype=np.float64)
        alpha_mode = tm_material.alphaMode or "OPAQUE"
        cutoff = tm_material.alphaCutoff if tm_material.alphaCutoff is not None else 0.5
        double_sided = bool(tm_material.doubleSided)
        infos = {}
    alpha = _gltf_alpha(base, alpha_mode, cutoff, name, path)

    def texture(slot: str, srgb: bool) -> Texture | None:
        image = getattr(tm_material, slot, None) if tm_material is not None else None
        if image is None:
            if slot in infos:
                raise ValueError(f"{path}: the {slot} image of material {name!r} could not be decoded")
            return None
        return textures.get(image, f"{path}: the {slot} of material {name!r}", srgb, *_sampler(header, infos.get(slot)))

    fields = {"shading": "pbr", "color": tuple(base[:3]), "metallic": float(metallic), "roughness": float(roughness),
              "emission": tuple(emission.tolist()), "double_sided": double_sided, **alpha,
              "texture": texture("baseColorTexture", True),
              "metallic_roughness_map": texture("metallicRoughnessTexture", False),
              "normal_map": texture("normalTexture", False), "emission_map": texture("emissiveTexture", True),
              "occlusion_map": texture("occlusionTexture", False)}
    if "normalTexture" in infos:
        fields["normal_scale"] = float(infos["normalTexture"].get("scale", 1.0))
    if "occlusionTexture" in infos:
        fields["occlusion_strength"] = float(infos["occlusionTexture"].get("strength", 1.0))
    return fields


def _mtl_map_path(tokens: list[str]) -> tuple[str, dict[str, list[str]]]:
    """The file name and the options (``-bm 0.5``, ...) of an MTL map statement's arguments."""
    arity = {"-bm": 1, "-blendu": 1, "-blendv": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
             "-texres": 1, "-type": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3}
    options, i = {}, 0
    while i < len(tokens) - 1 and tokens[i] in arity:
        n = arity[tokens[i]]
        options[tokens[i]] = tokens[i + 1:i + 1 + n]
        i += 1 + n
    return " ".join(tokens[i:]), options


# MTL statements read (lower case, as trimesh keeps them) and those that get a warning
_MTL_READ = {"newmtl", "kd", "ka", "ks", "ns", "ke", "d", "tr", "illum", "map_kd", "map_ks", "map_bump", "bump", "ni"}


def _mtl_opacity(kw: dict, name: str, path: str) -> float:
    """An MTL material's opacity: ``d`` (dissolve), else 1 - ``Tr``, else 1; clamped to [0, 1].
    ``d -halo f`` (a dissolve that depends on the view) is read as ``d f``, with a warning."""
    key = "d" if "d" in kw else "tr" if "tr" in kw else None
    if key is None:
        return 1.0
    tokens = [str(t) for t in np.atleast_1d(kw[key])]
    if key == "d" and tokens and tokens[0].lower() == "-halo":
        _warn(f"{path}: MTL material {name!r}: d -halo (a dissolve that depends on the view) is read as a plain d")
        tokens = tokens[1:]
    try:
        value = float(tokens[0])
    except (IndexError, ValueError):
        raise ValueError(f"{path}: MTL material {name!r}: {key} {' '.join(tokens)!r} is not numeric") from None
    return min(max(value if key == "d" else 1.0 - value, 0.0), 1.0)


def phong_fields(tm_material, base_dir: str | None, path: str, textures: _Textures) -> dict:
    """The wgraster Material fields (Phong) of an OBJ/MTL material (a trimesh SimpleMaterial,
    whose ``kwargs`` keep the MTL statements as written): K_D = Kd (kd 1), K_S = Ks (ks 1),
    n = Ns, emission = Ke, texture = map_Kd, specular_map = map_Ks, bump_map = map_Bump with
    -bm as bump_strength, opacity = d (or 1 - Tr) with alpha_mode "blend" when below 1; Ka is
    not read (ambient light scales K_D by ka)."""
    kw = {k.lower(): v for k, v in getattr(tm_material, "kwargs", {}).items()}
    name = getattr(tm_material, "name", None) or "unnamed"

    def numbers(key: str, fallback):
        value = kw.get(key)
        if value is None:
            return fallback
        try:
            v = np.asarray([float(x) for x in np.atleast_1d(value)])
        except ValueError:
            raise ValueError(f"{path}: MTL material {name!r}: {key} {value!r} is not numeric") from None
        return v if len(v) > 1 else float(v[0])

    def rgb(key: str, fallback) -> tuple[float, float, float]:
        v = numbers(key, None)
        if v is None:
            return fallback
        v = np.broadcast_to(np.asarray(v, dtype=np.float64).reshape(-1)[:3], (3,))
        return tuple(v.tolist())

    diffuse = rgb("kd", tuple((np.asarray(tm_material.diffuse[:3]) / 255).tolist())
                  if getattr(tm_material, "diffuse", None) is not None else (0.8, 0.8, 0.8))
    specular = rgb("ks", (0.0, 0.0, 0.0) if base_dir is not None else
                   tuple((np.asarray(tm_material.specular[:3]) / 255).tolist()))
    shininess = numbers("ns", getattr(tm_material, "glossiness", None) or 32.0)
    opacity = _mtl_opacity(kw, name, path)
    illum = numbers("illum", 2)
    if illum in (0, 1):
        specular = (0.0, 0.0, 0.0)      # illum 0 and 1: no highlight
    elif illum > 2:
        _warn(f"{path}: MTL material {name!r} has illum {illum:g} (reflection / refraction): rendered as illum 2")
    unread = sorted(k for k in kw if k not in _MTL_READ)
    if unread:
        _warn(f"{path}: MTL material {name!r}: statements {', '.join(unread)} are not read")

    def map_texture(key: str, srgb: bool) -> tuple[Texture | None, dict]:
        if key not in kw:
            return None, {}
        if base_dir is None:
            _warn(f"{path}: material {name!r}: {key} has no directory to be read from; not read")
            return None, {}
        file_name, options = _mtl_map_path([str(t) for t in np.atleast_1d(kw[key])])
        full = os.path.join(base_dir, file_name)
        if not os.path.isfile(full):
            raise FileNotFoundError(f"{path}: texture {file_name} of MTL material {name!r} not found at {full}")
        return _texture(lambda: full, f"{path}: texture {file_name} of MTL material {name!r}", srgb=srgb), options

    image = getattr(tm_material, "image", None)
    fields = {"shading": "phong", "color": diffuse, "kd": 1.0, "ks": 1.0 if any(specular) else 0.0,
              "specular": specular if any(specular) else (1.0, 1.0, 1.0), "shininess": float(shininess),
              "emission": rgb("ke", (0.0, 0.0, 0.0)),
              "texture": None if image is None else textures.get(image, f"{path}: map_Kd of material {name!r}", True)}
    if opacity < 1:
        fields.update(opacity=opacity, alpha_mode="blend")
    fields["specular_map"] = map_texture("map_ks", False)[0]
    bump, options = map_texture("map_bump" if "map_bump" in kw else "bump", False)
    if bump is not None:
        fields["bump_map"] = bump
        if "-bm" in options:
            fields["bump_strength"] = float(options["-bm"][0])
    return fields


def _check_obj(path: str) -> None:
    """Refuse an OBJ whose MTL file, or a map an MTL names, is missing (trimesh would load
    the rest without a word)."""
    base = os.path.dirname(os.path.abspath(path))
    with open(path, "rb") as f:
        libs = [m.decode("utf-8", "replace") for m in re.findall(rb"^mtllib[ \t]+(.+?)[ \t]*\r?$", f.read(), re.M)]
    for lib in libs:
        full = os.path.join(base, lib)
        if not os.path.isfile(full):
            raise FileNotFoundError(f"{path}: material library {lib} not found at {full}")
        with open(full, "rb") as f:
            for line in f:
                tokens = line.decode("utf-8", "replace").split()
                if tokens and (tokens[0].lower().startswith("map_") or tokens[0].lower() in ("bump", "disp", "refl")):
                    name, _ = _mtl_map_path(tokens[1:])
                    if name and not os.path.isfile(os.path.join(os.path.dirname(full), name)):
                        raise FileNotFoundError(f"{path}: texture {name} named by {lib} ({tokens[0]}) not found "
                                                f"at {os.path.join(os.path.dirname(full), name)}")


# ----------------------------------------------------------------------------- geometry


def _colors(tm_mesh, linear: bool, path: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(per-vertex, per-face) linear RGBA colours of a trimesh mesh (either may be None),
    clipped to [0, 1]. 8-bit colours are sRGB unless ``linear`` (glTF's COLOR_0 is linear);
    alpha is linear and kept (1 where the file gives none)."""
    visual = tm_mesh.visual
    kind = getattr(visual, "kind", None)
    raw, per = None, None
    if kind == "vertex":
        raw, per = np.asarray(visual.vertex_colors), "vertex"
    elif kind == "face":
        raw, per = np.asarray(visual.face_colors), "face"
    elif kind == "texture" and "color" in getattr(visual, "vertex_attributes", {}):
        raw, per = np.asarray(visual.vertex_attributes["color"]), "vertex"
    if raw is None:
        return None, None
    if not linear and raw.dtype == np.uint8:
        rgba = srgb_colors(raw).astype(np.float64)
    else:       # glTF's COLOR_0: linear floats, or normalised integers
        rgba = raw.astype(np.float64) / (np.iinfo(raw.dtype).max if np.issubdtype(raw.dtype, np.integer) else 1)
        if not linear:
            rgba = srgb_colors(np.clip(rgba, 0, 1)).astype(np.float64)
    if rgba.shape[1] == 3:
        rgba = np.column_stack([rgba, np.ones(len(rgba))])
    rgba = np.clip(rgba, 0, 1)
    return (rgba, None) if per == "vertex" else (None, rgba)


def mesh_from_trimesh(tm_mesh, *, smooth: bool = True, crease_angle: float = 60.0, keep_normals: bool | None = None,
                      linear_colors: bool = False, path: str = "mesh") -> Mesh:
    """A wgraster Mesh of a ``trimesh.Trimesh``, faces in the same order (so ``triangle_id``
    indexes its faces). Normals: the mesh's own (``keep_normals``; None: when trimesh holds
    vertex normals it was given) unless ``smooth=False``; else computed, split at edges
    sharper than ``crease_angle`` degrees (0 when not ``smooth``: faceted). Vertex colours
    become ``Mesh.colors``; face colours split vertices so that each face has its own."""
    if not (isinstance(crease_angle, int | float) and 0 <= crease_angle <= 180):
        raise ValueError(f"crease_angle must be a number of degrees in [0, 180], got {crease_angle!r}")
    faces = np.asarray(tm_mesh.faces, dtype=np.int64)
    positions = np.asarray(tm_mesh.vertices, dtype=np.float64)
    if len(faces) == 0 or len(positions) == 0:
        raise ValueError(f"{path}: holds no triangles")
    visual = getattr(tm_mesh, "visual", None)
    uv = getattr(visual, "uv", None)
    uvs = None if uv is None or len(uv) != len(positions) else np.asarray(uv, dtype=np.float64)[:, :2]
    vertex_colors, face_colors = _colors(tm_mesh, linear_colors, path)
    if keep_normals is None:
        keep_normals = "vertex_normals" in tm_mesh._cache.cache
    corner_ids, group_normals = [], None
    if not (smooth and keep_normals):
        groups, group_normals = crease_split(positions, faces, crease_angle if smooth else 0.0)
        corner_ids.append(groups)
    if face_colors is not None:
        _, color_id = np.unique(face_colors, axis=0, return_inverse=True)
        corner_ids.append(np.repeat(color_id.reshape(-1), 3))
    normals = np.asarray(tm_mesh.vertex_normals, dtype=np.float64) if smooth and keep_normals else None
    if corner_ids:
        faces, source, corner = weld(faces, len(positions), *corner_ids)
        positions = positions[source]
        uvs = None if uvs is None else uvs[source]
        vertex_colors = None if vertex_colors is None else vertex_colors[source]
        if normals is None:
            normals = np.where((corner >= 0)[:, None], group_normals[corner_ids[0][corner]], FALLBACK_NORMAL)
        else:
            normals = normals[source]
        if face_colors is not None:     # an unused vertex takes the first face's colour
            vertex_colors = face_colors[np.maximum(corner, 0) // 3]
    try:
        return Mesh.from_arrays(positions, faces, normals, uvs, colors=vertex_colors)
    except ValueError as exc:       # a file's NaN positions, zero normals, ...
        raise ValueError(f"{path}: {exc}") from None


def _geometry_key(tm_mesh) -> bytes:
    """Equal for two trimesh meshes with the same arrays (the geometry shared by nodes)."""
    h = hashlib.sha1()
    for a in (tm_mesh.vertices, tm_mesh.faces, getattr(tm_mesh.visual, "uv", None)):
        if a is not None:
            a = np.ascontiguousarray(a)
            h.update(str(a.shape).encode() + a.tobytes())
    kind = getattr(tm_mesh.visual, "kind", None)
    if kind in ("vertex", "face"):
        h.update(kind.encode() + np.ascontiguousarray(tm_mesh.visual.vertex_colors if kind == "vertex"
                                                      else tm_mesh.visual.face_colors).tobytes())
    elif kind == "texture" and "color" in tm_mesh.visual.vertex_attributes:
        h.update(np.ascontiguousarray(tm_mesh.visual.vertex_attributes["color"]).tobytes())
    if "vertex_normals" in tm_mesh._cache.cache:
        h.update(np.ascontiguousarray(tm_mesh.vertex_normals).tobytes())
    return h.digest()


# ----------------------------------------------------------------------------- scenes


@dataclass
class _Source:
    """How the geometries of one trimesh scene become wgraster meshes and materials."""

    path: str
    shading: str | None
    crease_angle: float
    linear_colors: bool = False
    keep_normals: Callable[[str], bool | None] = lambda name: None
    rank: Callable[[str], int] = lambda name: 0      # the order of sibling nodes (ties: the graph's)
    base_dir: str | None = None                      # where an OBJ's MTL maps are read from
    # (key, a function making the fields) of a geometry's material, when not trimesh's own
    material_of: Callable[[str, object], tuple[object, Callable[[], dict]]] | None = None


# The material of a mesh whose file gives none: the Material defaults, or, when the mesh has
# vertex or face colours, white and fully diffuse, so that a unit light shows the colours as stored.
PLAIN = {"shading": "phong"}
PLAIN_COLORED = {"shading": "phong", "color": (1.0, 1.0, 1.0), "kd": 1.0, "ks": 0.0}


def _stand_in(tm_material) -> bool:
    """Whether a trimesh material is the one trimesh makes up for uvs without a material (an
    OBJ with no MTL, ``TextureVisuals(uv=...)``): no image, no MTL statements, default colours."""
    import trimesh

    if type(tm_material) is not trimesh.visual.material.SimpleMaterial:
        return False
    default = trimesh.visual.material.SimpleMaterial()
    return tm_material.image is None and not tm_material.kwargs and all(
        np.array_equal(getattr(tm_material, k), getattr(default, k)) for k in ("diffuse", "ambient", "specular"))


def _has_colors(tm_mesh) -> bool:
    visual = tm_mesh.visual
    return getattr(visual, "kind", None) in ("vertex", "face") or \
        "color" in getattr(visual, "vertex_attributes", {})


def _finish_material(fields: dict, shading: str | None) -> Material:
    """A Material of ``fields``; a PBR one turned into the course's model by ``phong_from_pbr``
    when ``shading`` is flat, gouraud or phong."""
    if fields.get("shading") == "pbr" and shading not in (None, "pbr"):
        return phong_from_pbr(Material(**fields), shading)
    return Material(**(fields if shading is None else {**fields, "shading": shading}))


def build_scene(tm_scene, source: _Source) -> Scene:
    """The wgraster Scene of a ``trimesh.Scene``: one node per graph frame below the base
    frame, named as the frame, depth first (parents before children; siblings by
    ``source.rank``, then in the graph's edge order); frames with a triangle mesh draw it, the
    others are groups. Geometries with the same arrays share one Mesh; nodes with the same
    material share one Material."""
    import trimesh

    scene = Scene()
    graph = tm_scene.graph
    children: dict[str, list[tuple[str, dict]]] = {}
    for parent, child, data in graph.to_edgelist():
        children.setdefault(parent, []).append((child, data))
    meshes: dict[bytes, Mesh] = {}
    materials: dict[object, Material] = {}
    textures = _Textures()
    skipped = []
    count = 0

    def material_for(geom_name: str, geom) -> Material:
        if source.material_of is not None:      # a glTF file's material, by its index
            key, fields = source.material_of(geom_name, geom)
            if key not in materials:
                materials[key] = _finish_material(fields(), source.shading)
            return materials[key]
        tm_material = getattr(geom.visual, "material", None)
        if _stand_in(tm_material):
            tm_material = None
        key = id(tm_material) if tm_material is not None else _has_colors(geom)
        if key not in materials:
            if isinstance(tm_material, trimesh.visual.material.PBRMaterial):
                fields = pbr_fields(tm_material, None, None, textures, source.path)
            elif tm_material is not None:
                fields = phong_fields(tm_material, source.base_dir, source.path, textures)
            else:
                fields = dict(PLAIN_COLORED if key else PLAIN)
            materials[key] = _finish_material(fields, source.shading)
        return materials[key]

    def push(frame: str, parent_node) -> None:
        kids = sorted(children.get(frame, []), key=lambda kid: source.rank(kid[0]))   # stable: else edge order
        stack.extend((child, data, parent_node) for child, data in reversed(kids))

    stack: list[tuple[str, dict, object]] = []
    push(graph.base_frame, None)
    while stack:        # depth first, parents before their children
        child, data, parent_node = stack.pop()
        geom_name = data.get("geometry")
        geom = tm_scene.geometry.get(geom_name) if geom_name is not None else None
        transform = np.asarray(data.get("matrix", np.eye(4)), dtype=np.float64)
        if isinstance(geom, trimesh.Trimesh) and len(geom.faces) == 0:
            skipped.append(f"{child} (no faces)")
            geom = None
        if isinstance(geom, trimesh.Trimesh):
            key = _geometry_key(geom)
            if key not in meshes:
                meshes[key] = mesh_from_trimesh(geom, crease_angle=source.crease_angle,
                                                keep_normals=source.keep_normals(geom_name),
                                                linear_colors=source.linear_colors,
                                                path=f"{source.path} ({geom_name})")
            node = scene.add(meshes[key], material=material_for(geom_name, geom), transform=transform,
                             parent=parent_node, name=child)
            count += 1
        else:
            if geom is not None:
                skipped.append(f"{child} ({type(geom).__name__})")
            node = scene.group(transform=transform, parent=parent_node, name=child)
        push(child, node)
    if count == 0:
        raise ValueError(f"{source.path}: holds no triangles")
    if skipped:
        _warn(f"{source.path}: geometry that is not triangles is not drawn: {', '.join(skipped)}")
    reached = {node.name for node in scene.nodes}
    lost = [n for n in graph.nodes_geometry if n not in reached]
    if lost:
        _warn(f"{source.path}: nodes {', '.join(sorted(lost))} hang below a node trimesh does not read "
              "(a camera node); not loaded")
    return scene


def _trimesh_load(path: str, header: dict | None = None):
    """trimesh's scene of a file; a glTF file's ``header`` lets one that trimesh refuses for an
    alphaMode glTF does not define (which ``pbr_fields`` warns about) load without it."""
    import trimesh

    copy = _without_odd_alpha_modes(path, header) if header is not None else None
    try:
        if copy is not None:
            return trimesh.load(copy[0], file_type=copy[1], resolver=trimesh.resolvers.FilePathResolver(path),
                                process=False, force="scene")
        return trimesh.load(path, process=False, force="scene")
    except Exception as exc:     # trimesh's decoders raise anything from KeyError to struct.error
        raise ValueError(f"could not read {path}: {type(exc).__name__}: {exc}") from exc


def _without_odd_alpha_modes(path: str, header: dict) -> tuple[io.BytesIO, str] | None:
    """(the file's bytes, "gltf" or "glb") with the alphaModes glTF does not define removed from
    its JSON, or None when it has none (trimesh refuses a file with one)."""
    def odd(m) -> bool:
        mode = m.get("alphaMode", "OPAQUE") if isinstance(m, dict) else "OPAQUE"
        return not (isinstance(mode, str) and mode in _GLTF_ALPHA_MODES)

    materials = header.get("materials")
    if not isinstance(materials, list) or not any(odd(m) for m in materials):
        return None
    fixed = {**header, "materials": [{k: v for k, v in m.items() if k != "alphaMode"} if odd(m) else m
                                     for m in materials]}
    text = json.dumps(fixed).encode()
    with open(path, "rb") as f:
        data = f.read()
    if not (path.lower().endswith(".glb") or data[:4] == b"glTF"):
        return io.BytesIO(text), "gltf"
    length, chunk_len = struct.unpack_from("<I", data, 8)[0], struct.unpack_from("<I", data, 12)[0]
    rest = data[20 + chunk_len:length]      # the binary chunk (read_gltf_json checked the layout)
    text += b" " * (-len(text) % 4)
    return io.BytesIO(struct.pack("<IIIII", _GLB_MAGIC, 2, 20 + len(text) + len(rest), len(text), _GLB_JSON)
                      + text + rest), "glb"


@contextlib.contextmanager
def _malformed(path: str) -> Iterator[None]:
    """glTF JSON of the wrong structure (a missing key, an index out of range, a value of the
    wrong type) as a ValueError naming the file."""
    try:
        yield
    except (KeyError, IndexError, TypeError) as exc:
        raise ValueError(f"{path}: malformed glTF ({type(exc).__name__}: {exc})") from None


def load_scene(path: str | os.PathLike, *, shading: str | None = None, crease_angle: float = 60.0,
               up=None) -> Scene:
    """``Scene.load``: see its docstring."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"asset file not found: {path}")
    suffix = os.path.splitext(path)[1].lower()
    header = None
    if suffix in GLTF_SUFFIXES:
        header = read_gltf_json(path)
        with _malformed(path):
            _check_gltf(header, path)
    elif suffix == ".obj":
        _check_obj(path)
    tm_scene = _trimesh_load(path, header)
    if header is not None:
        with _malformed(path):
            scene = _gltf_scene(tm_scene, header, path, shading, crease_angle)
        scene.up = np.array([0.0, 1.0, 0.0])
    else:
        normals_in_file = _file_has_normals(path, suffix)
        scene = build_scene(tm_scene, _Source(path, shading, crease_angle, keep_normals=lambda name: normals_in_file,
                                              base_dir=os.path.dirname(os.path.abspath(path))))
    if up is not None:
        scene.up = np.asarray(up, dtype=np.float64).reshape(3)
    return scene


def _file_has_normals(path: str, suffix: str) -> bool:
    """Whether an OBJ (``vn``) or PLY (``nx``) file stores vertex normals."""
    if suffix not in (".obj", ".ply"):
        return False
    with open(path, "rb") as f:
        if suffix == ".ply":
            head = f.read(1 << 16).split(b"end_header")[0]
            return re.search(rb"^property\s+\w+\s+nx\s*$", head, re.M) is not None
        return re.search(rb"^vn\s", f.read(), re.M) is not None


def _gltf_scene(tm_scene, header: dict, path: str, shading: str | None, crease_angle: float) -> Scene:
    """The nodes, materials, lights and cameras of a glTF file."""
    prims = _gltf_primitives(header)
    names = list(tm_scene.geometry)
    if len(prims) != len(names):
        raise ValueError(f"{path}: trimesh read {len(names)} geometries from {len(prims)} primitives; "
                         "cannot match them to the file's materials")
    by_name = dict(zip(names, prims, strict=True))
    accessors = header.get("accessors", [])
    for name, (_, prim) in by_name.items():     # the order is trimesh's: hold it to the vertex counts
        if len(tm_scene.geometry[name].vertices) != accessors[prim["attributes"]["POSITION"]]["count"]:
            raise ValueError(f"{path}: cannot match trimesh's geometry {name!r} to the file's primitives")
    textures = _Textures()
    gltf_materials = header.get("materials", [])

    def material_of(name: str, geom) -> tuple[int, Callable[[], dict]]:
        index = by_name[name][0]
        # a primitive without a material takes glTF's default one (white, metallic 1, roughness 1)
        return index, lambda: pbr_fields(getattr(geom.visual, "material", None) if index >= 0 else None,
                                         gltf_materials[index] if index >= 0 else {}, header, textures, path)

    node_index = {n.get("name"): i for i, n in reversed(list(enumerate(header.get("nodes", []))))}
    scene = build_scene(tm_scene, _Source(path, shading, crease_angle, linear_colors=True,
                                          rank=lambda name: node_index.get(name, len(node_index)),
                                          keep_normals=lambda name: "NORMAL" in by_name[name][1].get("attributes", {}),
                                          material_of=material_of))
    lights, cameras = gltf_lights_and_cameras(header, path)
    for light in lights:
        scene.add(light)
    if cameras:
        centre, radius = scene.bounding_sphere()
    for name, cam, world in cameras:
        eye = world[:3, 3]
        far = 2 * (float(np.linalg.norm(eye - centre)) + radius)
        if cam.get("type") == "orthographic":
            o = cam.get("orthographic", {})
            scene.cameras.append(FileCamera(name, world, True, float(o.get("znear", 0.0)), float(o["zfar"]),
                                            far, xmag=abs(float(o["xmag"])), ymag=abs(float(o["ymag"]))))
        else:
            p = cam.get("perspective", {})
            scene.cameras.append(FileCamera(name, world, False, float(p["znear"]),
                                            float(p["zfar"]) if "zfar" in p else None, far, yfov=float(p["yfov"]),
                                            aspect_ratio=p.get("aspectRatio")))
    return scene


def scene_from_trimesh(tm, *, shading: str | None = None, crease_angle: float = 60.0) -> Scene:
    """``Scene.from_trimesh``: see its docstring."""
    import trimesh

    if isinstance(tm, trimesh.Trimesh):
        tm = trimesh.Scene(tm)
    if not isinstance(tm, trimesh.Scene):
        raise TypeError(f"expected a trimesh.Scene or trimesh.Trimesh, got {type(tm).__name__}")
    scene = build_scene(tm, _Source("trimesh scene", shading, crease_angle))
    if tm.has_camera:
        _warn("trimesh scene: its camera is not read (Scene.load reads a glTF file's cameras)")
    return scene


def single_mesh(tm, path: str, *, smooth: bool = True, crease_angle: float = 60.0,
                keep_normals: Callable[[str], bool | None] = lambda name: None, linear_colors: bool = False) -> Mesh:
    """The one mesh of a ``trimesh.Trimesh``, or of a ``trimesh.Scene`` that places one mesh
    once (its node's transform applied); a scene with more is refused."""
    import trimesh

    if isinstance(tm, trimesh.Trimesh):
        return mesh_from_trimesh(tm, smooth=smooth, crease_angle=crease_angle, keep_normals=keep_normals(""),
                                 linear_colors=linear_colors, path=path)
    if not isinstance(tm, trimesh.Scene):
        raise TypeError(f"expected a trimesh.Trimesh or trimesh.Scene, got {type(tm).__name__}")
    instances = [n for n in tm.graph.nodes_geometry if isinstance(tm.geometry.get(tm.graph[n][1]), trimesh.Trimesh)]
    if not instances:
        raise ValueError(f"{path}: holds no triangles")
    if len(instances) > 1:
        listed = ", ".join(sorted(instances)[:5]) + (", ..." if len(instances) > 5 else "")
        raise ValueError(f"{path} holds {len(instances)} meshes or mesh instances ({listed}); "
                         "Scene.load (Scene.from_trimesh) reads them as a scene")
    world, geom_name = tm.graph[instances[0]]
    mesh = mesh_from_trimesh(tm.geometry[geom_name], smooth=smooth, crease_angle=crease_angle,
                             keep_normals=keep_normals(geom_name), linear_colors=linear_colors, path=path)
    if not np.allclose(world, np.eye(4)):      # the node's placement, as the file shows the mesh
        mesh.positions = (mesh.positions @ world[:3, :3].T + world[:3, 3]).astype(np.float32)
        n = mesh.normals @ np.linalg.inv(world[:3, :3])
        mesh.normals = (n / np.linalg.norm(n, axis=1, keepdims=True)).astype(np.float32)
        if np.linalg.det(world[:3, :3]) < 0:
            mesh.faces = np.ascontiguousarray(mesh.faces[:, ::-1])
        mesh.validate()
    return mesh


def load_mesh(path: str | os.PathLike, *, smooth: bool = True, crease_angle: float = 60.0) -> Mesh:
    """``Mesh.load``: see its docstring."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"mesh file not found: {path}")
    suffix = os.path.splitext(path)[1].lower()
    if suffix in GLTF_SUFFIXES:
        header = read_gltf_json(path)
        tm = _trimesh_load(path, header)
        prims = dict(zip(tm.geometry, _gltf_primitives(header), strict=False))
        return single_mesh(tm, path, smooth=smooth, crease_angle=crease_angle, linear_colors=True,
                           keep_normals=lambda name: "NORMAL" in prims[name][1].get("attributes", {}))
    normals_in_file = _file_has_normals(path, suffix)
    return single_mesh(_trimesh_load(path), path, smooth=smooth, crease_angle=crease_angle,
                       keep_normals=lambda name: normals_in_file)


ASSET_READERS.update(single_mesh=single_mesh, load_mesh=load_mesh, load_scene=load_scene,
                     scene_from_trimesh=scene_from_trimesh)
