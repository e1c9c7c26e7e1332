"""The host's struct layouts (wgraster/layouts.py) are the shaders': this test parses the
struct declarations of shared/types.wgsl, shared/blocks.wgsl and tessellate.wgsl, lays them out itself by
WGSL's rules (alignment and size of f32 / u32 / i32, vecN, matCxR, nested structs and
arrays; a struct's size rounded up to its alignment) and compares every field's name, order,
type, offset and size, and every struct's size, with the numpy dtypes; a field or a struct
added on one side only fails. The constants layouts.py mirrors (light kinds, shading modes,
status words and fail bits, TILE, CLUSTER, MAX_LIGHTS, NO_CONE, NO_BOUNDS) are checked
against the shaders' values with test_constants' parser; what the pack_* functions write
is checked by field name."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pytest
from test_constants import WGSL

import wgraster as wr
from wgraster import layouts, packing
from wgraster.shaders import SHADER_DIR
from wgraster.shadows import ShadowView

STRUCT_FILES = ("shared/types.wgsl", "shared/blocks.wgsl", "tessellate.wgsl")
# families of WGSL constants (in STRUCT_FILES) whose host copy lives in layouts.py
LAYOUT_PREFIXES = ("LIGHT_", "SHADING_", "STATUS_", "FAIL_", "ALPHA_")
LAYOUT_NAMES = ("TILE", "CLUSTER", "MAX_LIGHTS", "NO_CONE", "NO_BOUNDS", "LAYER_SLOTS")


# ---- a WGSL struct parser and layout calculator ----------------------------------------------

def _source(rel: str) -> str:
    text = (SHADER_DIR / rel).read_text()
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def _split_top(text: str) -> list[str]:
    """Split at commas outside <...>."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "<") - (ch == ">")
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts if p.strip()]


@dataclass
class Field:
    name: str
    type: str
    align_attr: int | None = None
    size_attr: int | None = None


def parse_structs(text: str) -> dict[str, list[Field]]:
    """``struct Name { field: type, ... }`` declarations of WGSL source (comments removed)."""
    out: dict[str, list[Field]] = {}
    for name, body in re.findall(r"\bstruct\s+(\w+)\s*\{([^}]*)\}", text):
        assert "#" not in body, f"struct {name}: preprocessor directives inside a struct are not supported"
        fields = []
        for decl in _split_top(body):
            attrs = dict(re.findall(r"@(\w+)\(\s*(\d+)\s*\)", decl))
            assert set(attrs) <= {"align", "size"}, f"struct {name}: unsupported attribute in {decl!r}"
            decl = re.sub(r"@\w+\([^)]*\)", "", decl).strip()
            m = re.fullmatch(r"(\w+)\s*:\s*(.+)", decl, re.S)
            assert m, f"struct {name}: cannot parse member {decl!r}"
            fields.append(Field(m[1], re.sub(r"\s+", "", m[2]),
                                int(attrs["align"]) if "align" in attrs else None,
                                int(attrs["size"]) if "size" in attrs else None))
        assert name not in out, f"struct {name} declared twice"
        out[name] = fields
    return out


SCALARS = {"f32": np.dtype("<f4"), "u32": np.dtype("<u4"), "i32": np.dtype("<i4")}
_SUFFIX = {"f": "f32", "u": "u32", "i": "i32"}


def _round_up(n: int, k: int) -> int:
    return -(-n // k) * k


def _const(expr: str) -> int:
    if expr.rstrip("u").isdigit():
        return int(expr.rstrip("u"))
    (_, _, value), *_ = WGSL[expr]
    return int(value)


@dataclass
class Layout:
    """A WGSL type's alignment and size, its numpy image, and for a struct its members'
    (name, offset, Layout)."""

    align: int
    size: int
    dtype: np.dtype
    members: list[tuple[str, int, Layout]] | None = None
    stride: int | None = None        # arrays: element stride
    element: Layout | None = None    # arrays: element layout


class Layouts:
    """WGSL layout rules over the structs of some files."""

    def __init__(self, structs: dict[str, list[Field]]):
        self.structs = structs
        self.cache: dict[str, Layout] = {}

    def of(self, t: str) -> Layout:
        if t in SCALARS:
            return Layout(4, 4, SCALARS[t])
        if m := re.fullmatch(r"vec([234])(?:<(\w+)>|([fui]))", t):
            n, scalar = int(m[1]), m[2] or _SUFFIX[m[3]]
            return Layout({2: 8, 3: 16, 4: 16}[n], 4 * n, np.dtype((SCALARS[scalar], (n,))))
        if m := re.fullmatch(r"mat([234])x([234])(?:<f32>|f)", t):
            cols, rows = int(m[1]), int(m[2])
            col = self.of(f"vec{rows}f")
            assert rows != 3, "mat Cx3: numpy has no padded-column image"
            return Layout(col.align, cols * _round_up(col.size, col.align), np.dtype((SCALARS["f32"], (cols, rows))))
        if m := re.fullmatch(r"array<(.+),(\w+)>", t):
            e = self.of(m[1])
            n = _const(m[2])
            stride = _round_up(e.size, e.align)
            assert stride == e.dtype.itemsize, f"{t}: element stride {stride} != its image's itemsize"
            return Layout(e.align, n * stride, np.dtype((e.dtype, (n,))), stride=stride, element=e)
        if t in self.structs:
            return self.struct(t)
        raise AssertionError(f"unsupported WGSL type {t!r}")

    def struct(self, name: str) -> Layout:
        if name in self.cache:
            return self.cache[name]
        offset, align, members = 0, 1, []
        for f in self.structs[name]:
            lay = self.of(f.type)
            a = f.align_attr or lay.align
            size = f.size_attr or lay.size
            offset = _round_up(offset, a)
            members.append((f.name, offset, lay))
            offset += size
            align = max(align, a)
        size = _round_up(offset, align)
        dtype = np.dtype({"names": [n for n, _, _ in members], "formats": [lay.dtype for _, _, lay in members],
                          "offsets": [o for _, o, _ in members], "itemsize": size})
        self.cache[name] = Layout(align, size, dtype, members)
        return self.cache[name]


def uniform_violations(lay: Layout, where: str) -> list[str]:
    """WGSL's extra rules for the uniform address space: array strides are multiples of 16,
    struct and array members start at multiples of 16 and a struct member is followed by
    a gap to a multiple of 16."""
    bad = []
    if lay.stride is not None:
        if lay.stride % 16:
            bad.append(f"{where}: uniform array stride {lay.stride} is not a multiple of 16")
        bad += uniform_violations(lay.element, f"{where}[]")
    for i, (name, offset, m) in enumerate(lay.members or []):
        if (m.members is not None or m.stride is not None) and offset % 16:
            bad.append(f"{where}.{name}: offset {offset} of a struct or array member is not a multiple of 16")
        after = lay.members[i + 1][1] if i + 1 < len(lay.members) else None
        if m.members is not None and after is not None and after < _round_up(offset + m.size, 16):
            bad.append(f"{where}.{lay.members[i + 1][0]}: follows struct member {name} too closely")
        bad += uniform_violations(m, f"{where}.{name}")
    return bad


STRUCTS = {rel: parse_structs(_source(rel)) for rel in STRUCT_FILES}
ALL = Layouts({name: fields for structs in STRUCTS.values() for name, fields in structs.items()})


# ---- the calculator against the WGSL specification's own example ------------------------------

def test_layout_rules_reproduce_the_wgsl_specs_example():
    """Memory layout example of the WGSL specification (structs A and B)."""
    lay = Layouts(parse_structs("""
        struct A { u: f32, v: f32, w: vec2<f32>, x: f32, }
        struct B { a: vec2<f32>, b: vec3<f32>, c: f32, d: f32, e: A, f: vec3<f32>, g: array<A, 3>, h: i32, }
        struct C { m: mat4x4f, n: mat2x2<f32>, @align(32) p: u32, @size(20) q: vec4u, }
    """))
    a, b, c = lay.struct("A"), lay.struct("B"), lay.struct("C")
    assert (a.align, a.size, [o for _, o, _ in a.members]) == (8, 24, [0, 4, 8, 16])
    assert (b.align, b.size, [o for _, o, _ in b.members]) == (16, 160, [0, 16, 28, 32, 40, 64, 80, 152])
    assert lay.of("array<A,3>").size == 72 and lay.of("array<A,3>").stride == 24
    assert (c.align, c.size, [o for _, o, _ in c.members]) == (32, 160, [0, 64, 96, 112])
    assert uniform_violations(b, "B")       # e at 40, g's stride 24: not allowed in a uniform


# ---- layouts.py against the shaders -------------------------------------------------------------

def test_every_wgsl_struct_has_a_dtype_and_every_dtype_a_struct():
    wgsl = {name: rel for rel, structs in STRUCTS.items() for name in structs}
    host = {name: rel for name, (rel, _) in layouts.STRUCTS.items()}
    assert host == wgsl, f"only in WGSL: {sorted(set(wgsl) - set(host))}, on the host: {sorted(set(host) - set(wgsl))}"
    for name, (_, dtype) in layouts.STRUCTS.items():
        assert getattr(layouts, name) is dtype


@pytest.mark.parametrize("name", sorted(ALL.structs))
def test_dtype_matches_the_wgsl_struct(name):
    want = ALL.struct(name)
    _, got = layouts.STRUCTS[name]
    assert list(got.names) == [n for n, _, _ in want.members], f"{name}: fields (in order) differ"
    for field, offset, lay in want.members:
        dt, off = got.fields[field][:2]
        assert off == offset, f"{name}.{field}: host offset {off}, WGSL {offset}"
        assert dt.itemsize == lay.size, f"{name}.{field}: host size {dt.itemsize}, WGSL {lay.size}"
        assert dt == lay.dtype, f"{name}.{field}: host type {dt}, WGSL {lay.dtype}"
    assert got.itemsize == want.size, f"{name}: host size {got.itemsize}, WGSL {want.size}"
    assert got == want.dtype


def test_uniform_bindings_satisfy_the_uniform_layout_rules():
    """Every ``var<uniform>`` of the passes (Frame, Chunk, ViewRays, array<Light, MAX_LIGHTS>,
    ...) whose type is a shared struct, or an array of one, is valid in the uniform address
    space, and LIGHTS_BYTES is the lights uniform's size."""
    seen = set()
    for path in sorted(SHADER_DIR.rglob("*.wgsl")):
        for t in re.findall(r"var<uniform>\s*\w+\s*:\s*([^;]+);", _source(str(path.relative_to(SHADER_DIR)))):
            t = re.sub(r"\s+", "", t)
            inner = re.fullmatch(r"array<(\w+),\w+>", t)
            if (inner[1] if inner else t) in ALL.structs:
                seen.add(t)
                assert not uniform_violations(ALL.of(t), t)
    assert {"Frame", "Chunk", "ViewRays", "array<Light,MAX_LIGHTS>"} <= seen, seen
    assert layouts.LIGHTS_BYTES == ALL.of("array<Light,MAX_LIGHTS>").size


def test_byte_sizes_are_the_wgsl_sizes():
    size = {name: ALL.struct(name).size for name in ALL.structs}
    assert layouts.RECORD_BYTES == packing.RECORD_BYTES == size["RasterTri"]
    assert layouts.CLIP_ENTRY_BYTES == packing.CLIP_ENTRY_BYTES == size["ClipEntry"]
    assert layouts.COHERENT_BLOCK_BYTES == packing.COHERENT_BLOCK_BYTES == size["CoherentBlock"]
    assert layouts.FEW_BLOCK_BYTES == packing.FEW_BLOCK_BYTES == size["FewBlock"]
    assert layouts.VIEW_RAYS_BYTES == packing.VIEW_RAYS_BYTES == size["ViewRays"]
    assert layouts.CLUSTER_BYTES == size["Cluster"]
    # the frame buffer: Frame at 0 and ViewRays at FRAME_RAYS_OFFSET, each bound at a uniform offset
    assert packing.FRAME_RAYS_OFFSET % 256 == 0 and packing.FRAME_RAYS_OFFSET >= size["Frame"]
    assert packing.FRAME_BYTES >= packing.FRAME_RAYS_OFFSET + size["ViewRays"]
    assert packing.CHUNK_STRIDE % 256 == 0 and packing.CHUNK_STRIDE >= size["Chunk"]
    assert layouts.FrameBuffer.itemsize == packing.FRAME_BYTES


def test_layouts_holds_the_mirrored_wgsl_constants():
    """Each constant of the struct files in the mirrored families has its host copy in
    layouts.py with the shaders' value, and layouts.py has no member of those families that
    the shaders lack."""
    wgsl = {name: defs[0] for name, defs in WGSL.items()
            if any(where == rel for where, _, _ in defs for rel in STRUCT_FILES)
            and (name.startswith(LAYOUT_PREFIXES) or name in LAYOUT_NAMES)}
    assert set(LAYOUT_NAMES) <= set(wgsl)
    for name, (where, typ, value) in wgsl.items():
        assert hasattr(layouts, name), f"{name} ({where}) has no copy in wgraster/layouts.py"
        host = getattr(layouts, name)
        if typ == "f32":
            assert type(host) is float and np.float32(host) == np.float32(value), (name, host, value)
        else:
            assert type(host) is int and host == value, (name, host, value)
    host_only = [n for n in vars(layouts) if n.startswith(LAYOUT_PREFIXES) and n not in wgsl]
    assert not host_only, f"not in {STRUCT_FILES}: {host_only}"


# ---- what pack_* writes, read back by field name ------------------------------------------------

def _texture():
    return wr.Texture(np.random.default_rng(0).random((4, 4, 3)), srgb=False)


def test_pack_lights_writes_each_kind_and_its_parameters():
    lights = [wr.AmbientLight(intensity=0.5), wr.DirectionalLight((0, -1, 0), intensity=2.0),
              wr.PointLight((1, 2, 3), falloff=False), wr.SpotLight(inner_angle=10, outer_angle=20, exponent=3),
              wr.AreaLight(shape="rect", size=(2.0, 0.5), samples=4, shadow=wr.Shadow(pcf=5)),
              wr.AreaLight(shape="disc", size=1.0)]
    views = [ShadowView(wr.Camera.look_at((0, 5, 0), (0, 0, 1)), 0.01, 3)]
    rec = packing.pack_lights(lights, views).view(layouts.Light)
    assert len(rec) == layouts.MAX_LIGHTS
    assert list(rec["kind"][:5]) == [layouts.LIGHT_DIRECTIONAL, layouts.LIGHT_POINT, layouts.LIGHT_SPOT,
                                     layouts.LIGHT_AREA, layouts.LIGHT_AREA]
    np.testing.assert_array_equal(rec["color"][0], [2, 2, 2, 0])
    np.testing.assert_array_equal(rec["direction"][0], [0, -1, 0, 0])
    np.testing.assert_array_equal(rec["position"][1], [1, 2, 3, 0])
    assert rec["params"][1, 3] == 0.0 and rec["params"][2, 3] == 1.0      # falloff
    np.testing.assert_allclose(rec["params"][2, :3], [np.cos(np.radians(10)), np.cos(np.radians(20)), 3], rtol=1e-6)
    np.testing.assert_array_equal(rec["params"][3], [1.0, 0.25, 0.0, 4])  # half extents, rect, samples
    np.testing.assert_array_equal(rec["params"][4], [0.5, 0.5, 1.0, 8])   # radius, disc
    np.testing.assert_allclose(rec["axis"][3], [1, 0, 0, 1.0])            # tangent, area
    np.testing.assert_array_equal(rec["shadow"][:5], [[0, 0, 0, 0]] * 3 + [[0, 1, 5, 0]] + [[0, 0, 0, 0]])
    np.testing.assert_array_equal(rec["shadow_bias"][3], [1.0, 1.5, 0, 0])
    assert not rec[5:].tobytes().strip(b"\0")


def test_pack_materials_keeps_relief_and_displacement_apart():
    t = [_texture() for _ in range(3)]
    slot = {id(x): i for i, x in enumerate(t)}
    mats = [wr.Material(texture=t[0],
                        relief=wr.Relief(t[1], depth=0.3, linear_steps=5, binary_steps=2, shadow_steps=0)),
            wr.Material(shading="flat", double_sided=True, displacement=wr.Displacement(t[2], scale=0.25)),
            wr.Material(bump_map=t[1], bump_strength=0.125)]
    rec = packing.pack_materials(mats, slot).view(layouts.Material)
    assert list(rec["relief_map"]) == [1, -1, -1] and list(rec["displace_map"]) == [-1, 2, -1]
    np.testing.assert_array_equal(rec["maps"], [[0, -1, -1, -1], [-1, -1, -1, -1], [-1, -1, 1, -1]])
    assert (rec["relief_linear"][0], rec["relief_binary"][0], rec["relief_shadow"][0]) == (5, 2, 0)
    assert (rec["relief_linear"][2], rec["relief_binary"][2], rec["relief_shadow"][2]) == (24, 8, 1)  # defaults
    np.testing.assert_allclose(rec["detail"][:, :3], [[0.05, 0.3, 0], [0.05, 0.25, 16], [0.125, 0.05, 16]], rtol=1e-6)
    assert list(rec["shading"]) == [layouts.SHADING_PHONG, layouts.SHADING_FLAT, layouts.SHADING_PHONG]
    assert list(rec["cull_back"]) == [1, 0, 1] and list(rec["double_sided"]) == [0, 1, 0]
    np.testing.assert_allclose(rec["lit"]["color"][0], [0.8, 0.8, 0.8, 1], rtol=1e-6)   # alpha: opacity
    assert list(rec["alpha_mode"]) == [layouts.ALPHA_OPAQUE] * 3
    m = mats[0]
    m.displacement = wr.Displacement(t[2])        # set after construction: still refused
    with pytest.raises(ValueError, match="both"):
        packing.pack_materials([m], slot)


def test_pack_materials_writes_opacity_and_alpha_modes():
    mats = [wr.Material(opacity=0.25), wr.Material(opacity=0.5, alpha_mode="opaque"),
            wr.Material(alpha_mode="mask", alpha_cutoff=0.75), wr.Material(alpha_mode="blend")]
    rec = packing.pack_materials(mats, {}).view(layouts.Material)
    assert list(rec["alpha_mode"]) == [layouts.ALPHA_BLEND, layouts.ALPHA_OPAQUE, layouts.ALPHA_MASK,
                                       layouts.ALPHA_BLEND]
    np.testing.assert_array_equal(rec["lit"]["color"][:, 3], np.float32([0.25, 0.5, 1, 1]))
    np.testing.assert_array_equal(rec["alpha_cutoff"], np.float32([0.5, 0.5, 0.75, 0.5]))


def test_pack_frame_and_instances_by_field():
    cam = wr.Camera.orthographic_look_at((0, 0, 5), width=33, height=17)
    buf = packing.pack_frame(cam, [wr.AmbientLight(intensity=0.5), wr.PointLight()], (1, 0, 0, 1), 4, 10, 20, 30, 40)
    f = buf.view(layouts.FrameBuffer)["frame"][0]
    assert tuple(f["size"]) == (33, 17) and tuple(f["tiles"]) == (3, 2) and f["num_tiles"] == 6
    assert (f["num_lights"], f["small_dim"], f["record_capacity"], f["list_capacity"]) == (1, 4, 10, 20)
    assert (f["num_vertices"], f["clip_capacity"], f["background"]) == (30, 40, 0xFF0000FF)
    assert f["eye"][3] == 0.0 and tuple(f["ambient"][:3]) == (0.5, 0.5, 0.5)
    np.testing.assert_array_equal(f["view_proj"].T, (cam.projection_matrix @ cam.view_matrix).astype(np.float32))
    mirrored = wr.scale(1, -1, 1)
    words = packing.pack_instances([np.eye(4), mirrored], [3, 4], [0, 12], [0, 1], [1, 16], [1.0, 0.0])
    rec = words.view(layouts.Instance)
    assert list(rec["mirrored"]) == [0, 1] and list(rec["cells"]) == [1, 16] and list(rec["tri_offset"]) == [0, 12]
    assert list(rec["material"]) == [3, 4] and list(rec["node"]) == [0, 1] and list(rec["cone_scale"]) == [1.0, 0.0]
    np.testing.assert_array_equal(rec["normal_matrix"][1].T, np.linalg.inv(mirrored).T)
