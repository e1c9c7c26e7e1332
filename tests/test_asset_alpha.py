"""Transparency as asset files give it (wgraster.assets): glTF's alphaMode, alphaCutoff and
baseColorFactor alpha as Material.opacity / alpha_mode / alpha_cutoff (from the file's JSON and
from a trimesh PBRMaterial), the base colour texture's alpha channel, MTL d and Tr, and the
warnings only where something is not read. Scenes are inspected, not rendered."""

from __future__ import annotations

import io
import json
import struct
import warnings

import numpy as np
import pytest
import trimesh
from PIL import Image
from test_assets import asset_warnings, pbr, png_bytes, quad_gltf, with_material

import wgraster as wr


def load_quiet(path, **options) -> tuple[wr.Scene, list[str]]:
    """The scene of a file and its AssetWarnings' messages."""
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        scene = wr.Scene.load(path, **options)
    return scene, asset_warnings(record)


def as_glb(gltf_path, glb_path) -> None:
    """The .gltf file (its buffers and images are data URIs) as a GLB with a JSON chunk only."""
    text = gltf_path.read_bytes()
    text += b" " * (-len(text) % 4)
    glb_path.write_bytes(struct.pack("<IIIII", 0x46546C67, 2, 20 + len(text), len(text), 0x4E4F534A) + text)


# -- glTF: alphaMode, alphaCutoff, baseColorFactor alpha -------------------------------------------


@pytest.mark.parametrize("gltf, expected", [
    ({"alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.25, 0.4]}}, (0.4, "blend", 0.5)),
    ({"alphaMode": "MASK", "alphaCutoff": 0.3}, (1.0, "mask", 0.3)),
    ({"alphaMode": "MASK", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.6]}}, (0.6, "mask", 0.5)),
    # OPAQUE ignores alpha: the factor is kept, the mode says opaque
    ({"alphaMode": "OPAQUE", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.5]}}, (0.5, "opaque", 0.5)),
    # no alphaMode: glTF's default, OPAQUE, also when the factor's alpha is below 1
    ({"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.7]}}, (0.7, "opaque", 0.5)),
    ({}, (1.0, "opaque", 0.5)),
    ({"alphaMode": "BLEND", "alphaCutoff": 2.0}, (1.0, "blend", 1.0)),       # a cutoff only MASK reads
], ids=["blend", "mask", "mask-default-cutoff", "opaque-ignores-alpha", "default-with-alpha", "default", "blend-cut"])
@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_gltf_alpha_fields_without_warnings(tmp_path, gltf, expected, suffix):
    path = tmp_path / "m.gltf"
    quad_gltf(path, materials=[{"name": "m", **gltf}])
    if suffix == ".glb":
        as_glb(path, tmp_path / "m.glb")
        path = tmp_path / "m.glb"
    scene, messages = load_quiet(path)
    material = scene.node("quad").material
    assert (material.opacity, material.alpha_mode, material.alpha_cutoff) == pytest.approx(expected)
    assert material.alpha_mode == expected[1] and material.resolved_alpha_mode == expected[1]
    assert messages == []


def test_a_primitive_without_a_material_is_opaque(tmp_path):
    quad_gltf(tmp_path / "bare.gltf")
    material = load_quiet(tmp_path / "bare.gltf")[0].node("quad").material
    assert (material.opacity, material.resolved_alpha_mode) == (1.0, "opaque")


def test_the_alpha_fields_survive_the_phong_mapping(tmp_path):
    quad_gltf(tmp_path / "m.gltf", materials=[{"name": "m", "alphaMode": "MASK", "alphaCutoff": 0.3,
                                               "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.8]}}])
    scene, messages = load_quiet(tmp_path / "m.gltf", shading="phong")
    material = scene.node("quad").material
    assert material.shading == "phong" and messages == []
    assert (material.opacity, material.alpha_mode, material.alpha_cutoff) == pytest.approx((0.8, "mask", 0.3))


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_an_unknown_alpha_mode_is_named_and_renders_opaque(tmp_path, suffix):
    path = tmp_path / "odd.gltf"
    quad_gltf(path, materials=[{"name": "odd", "alphaMode": "ADDITIVE",
                                "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 0.5]}}])
    if suffix == ".glb":
        as_glb(path, tmp_path / "odd.glb")
        path = tmp_path / "odd.glb"
    scene, messages = load_quiet(path)
    material = scene.node("quad").material
    assert (material.alpha_mode, material.opacity, material.color) == ("opaque", 0.5, (0.2, 0.4, 0.6))
    assert len(messages) == 1 and "'odd' has alphaMode 'ADDITIVE'" in messages[0] and str(path) in messages[0]
    assert "opaque" in messages[0]
    assert wr.Mesh.load(path).num_triangles == 2        # the geometry alone loads too


def test_lower_case_alpha_mode_is_not_gltf(tmp_path):
    quad_gltf(tmp_path / "m.gltf", materials=[{"name": "m", "alphaMode": "blend"}])
    scene, messages = load_quiet(tmp_path / "m.gltf")
    assert scene.node("quad").material.alpha_mode == "opaque"
    assert len(messages) == 1 and "alphaMode 'blend'" in messages[0]


def test_a_mask_cutoff_above_one_drops_every_pixel(tmp_path):
    quad_gltf(tmp_path / "m.gltf", materials=[{"name": "m", "alphaMode": "MASK", "alphaCutoff": 1.5}])
    with pytest.warns(wr.AssetWarning, match="'m' has alphaCutoff 1.5, above 1: every pixel is dropped"):
        material = wr.Scene.load(tmp_path / "m.gltf").node("quad").material
    assert (material.opacity, material.alpha_mode, material.alpha_cutoff) == (0.0, "mask", 1.0)


@pytest.mark.parametrize("gltf, needle", [
    ({"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1.5]}}, "baseColorFactor alpha of 1.5"),
    ({"alphaMode": "MASK", "alphaCutoff": -0.1}, "alphaCutoff -0.1"),
])
def test_alpha_out_of_glTF_range_is_an_error_naming_the_file(tmp_path, gltf, needle):
    path = tmp_path / "bad.gltf"
    quad_gltf(path, materials=[{"name": "m", **gltf}])
    with pytest.raises(ValueError, match=needle) as info:
        wr.Scene.load(path)
    assert str(path) in str(info.value)


def test_a_trimesh_pbr_material_gives_the_same_fields():
    def quad(material) -> trimesh.Trimesh:
        return with_material(trimesh.creation.box(), material)

    tm = trimesh.Scene()
    tm.add_geometry(quad(pbr("glass", [255, 255, 255, 102], alphaMode="BLEND")), node_name="glass")
    tm.add_geometry(quad(pbr("leaf", [0, 255, 0, 255], alphaMode="MASK", alphaCutoff=0.3)), node_name="leaf")
    tm.add_geometry(quad(pbr("all", [0, 0, 255, 255], alphaMode="MASK", alphaCutoff=0.0)), node_name="all")
    tm.add_geometry(quad(pbr("solid", [255, 0, 0, 128])), node_name="solid")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        scene = wr.Scene.from_trimesh(tm)
    assert asset_warnings(record) == []
    fields = {name: (scene.node(name).material.opacity, scene.node(name).material.alpha_mode,
                     scene.node(name).material.alpha_cutoff) for name in ("glass", "leaf", "all", "solid")}
    assert fields == {"glass": pytest.approx((0.4, "blend", 0.5)), "leaf": pytest.approx((1.0, "mask", 0.3)),
                      "all": (1.0, "mask", 0.0), "solid": pytest.approx((128 / 255, "opaque", 0.5))}


# -- the base colour texture's alpha ---------------------------------------------------------------


def palette_png(rgba: np.ndarray) -> bytes:
    """A palette PNG of ``rgba``, one palette entry per pixel, alpha in its tRNS chunk."""
    h, w = rgba.shape[:2]
    image = Image.fromarray(np.arange(h * w, dtype=np.uint8).reshape(h, w), "P")
    image.putpalette(rgba[..., :3].reshape(-1).tolist())
    out = io.BytesIO()
    image.save(out, format="PNG", transparency=bytes(rgba[..., 3].reshape(-1).tolist()))
    return out.getvalue()


ALPHA = np.array([[0, 64, 128], [192, 255, 1]], np.uint8)


@pytest.mark.parametrize("kind", ["rgba", "rgb", "grey-alpha", "palette"])
def test_the_base_colour_texture_keeps_its_alpha(tmp_path, kind):
    rgb = np.stack([np.full((2, 3), 200), np.full((2, 3), 100), np.full((2, 3), 50)], axis=-1).astype(np.uint8)
    image, alpha = {
        "rgba": (np.dstack([rgb, ALPHA]), ALPHA),
        "rgb": (rgb, np.full((2, 3), 255)),
        "grey-alpha": (np.dstack([rgb[..., 0], ALPHA]), ALPHA),
        "palette": (np.dstack([rgb, ALPHA]), ALPHA),
    }[kind]
    data = palette_png(image) if kind == "palette" else png_bytes(image)
    quad_gltf(tmp_path / "t.gltf", images=[data], materials=[
        {"name": "m", "alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    scene, messages = load_quiet(tmp_path / "t.gltf")
    texture = scene.node("quad").material.texture
    assert messages == [] and texture.srgb and texture.size == (3, 2)
    np.testing.assert_array_equal(texture.levels[0][..., 3], alpha)          # row 0: the image's top
    np.testing.assert_allclose(texture.linear(0)[..., 3], alpha / 255, atol=1e-7)


# -- OBJ / MTL: d and Tr ------------------------------------------------------------------------------


def obj_with(tmp_path, mtl: str) -> wr.Scene:
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                    "usemtl m\nf 1/1 2/2 3/3\n")
    (tmp_path / "m.mtl").write_text(f"newmtl m\nKd 0.5 0.5 0.5\n{mtl}\n")
    return tmp_path / "m.obj"


@pytest.mark.parametrize("statement, expected", [
    ("d 0.25", (0.25, "blend")), ("Tr 0.75", (0.25, "blend")), ("d 1", (1.0, None)), ("Tr 0", (1.0, None)),
    ("d 0", (0.0, "blend")), ("d 1.5", (1.0, None)), ("", (1.0, None)),
], ids=["d", "Tr", "d-opaque", "Tr-opaque", "d-zero", "d-above-one", "neither"])
def test_mtl_dissolve_is_the_opacity(tmp_path, statement, expected):
    scene, messages = load_quiet(obj_with(tmp_path, statement))
    material = scene.nodes[0].material
    assert (material.opacity, material.alpha_mode) == pytest.approx(expected)
    assert material.resolved_alpha_mode == ("blend" if expected[0] < 1 else "opaque")
    assert messages == []


def test_mtl_alpha_map_is_warned_and_the_map_kd_alpha_kept(tmp_path):
    Image.fromarray(np.dstack([np.full((2, 3, 3), 90, np.uint8), ALPHA])).save(tmp_path / "leaf.png")
    Image.fromarray(ALPHA).save(tmp_path / "leaf_alpha.png")
    scene, messages = load_quiet(obj_with(tmp_path, "d 0.5\nmap_Kd leaf.png\nmap_d leaf_alpha.png"))
    material = scene.nodes[0].material
    assert (material.opacity, material.alpha_mode) == (0.5, "blend")
    np.testing.assert_array_equal(material.texture.levels[0][..., 3], ALPHA)
    assert len(messages) == 1 and "statements map_d are not read" in messages[0]


def test_mtl_halo_dissolve_is_read_as_plain_d(tmp_path):
    scene, messages = load_quiet(obj_with(tmp_path, "d -halo 0.6"))
    assert scene.nodes[0].material.opacity == pytest.approx(0.6)
    assert len(messages) == 1 and "d -halo" in messages[0]


def test_no_transparency_warnings_remain_in_a_gltf_scene(tmp_path):
    """A file mixing the three modes loads without a word (the trimesh export of a scene)."""
    tm = trimesh.Scene()
    for i, (name, mode, alpha) in enumerate((("a", "OPAQUE", 255), ("b", "MASK", 200), ("c", "BLEND", 51))):
        box = with_material(trimesh.creation.box(), pbr(name, [255, 255, 255, alpha], alphaMode=mode))
        tm.add_geometry(box, node_name=name, transform=trimesh.transformations.translation_matrix([2 * i, 0, 0]))
    tm.export(tmp_path / "modes.glb")
    header = json.loads((tmp_path / "modes.glb").read_bytes()[20:20 + struct.unpack_from(
        "<I", (tmp_path / "modes.glb").read_bytes(), 12)[0]])
    assert sorted(m.get("alphaMode", "OPAQUE") for m in header["materials"]) == ["BLEND", "MASK", "OPAQUE"]
    scene, messages = load_quiet(tmp_path / "modes.glb")
    assert messages == []
    assert {n: (scene.node(n).material.alpha_mode, round(scene.node(n).material.opacity, 3)) for n in "abc"} == \
        {"a": ("opaque", 1.0), "b": ("mask", round(200 / 255, 3)), "c": ("blend", 0.2)}


def test_an_unknown_alpha_mode_in_a_glb_with_a_binary_chunk(tmp_path):
    """trimesh refuses such a file; wgraster loads a copy without that alphaMode (its binary
    chunk kept) and reads the material from the file's own JSON."""
    box = with_material(trimesh.creation.box(), pbr("odd", [255, 128, 0, 255], alphaMode="BLEND"))
    box.export(tmp_path / "box.glb")
    data = (tmp_path / "box.glb").read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    header = json.loads(data[20:20 + length])
    header["materials"][0]["alphaMode"] = "ADDITIVE"
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 4)
    rest = data[20 + length:]
    (tmp_path / "odd.glb").write_bytes(struct.pack("<IIIII", 0x46546C67, 2, 20 + len(text) + len(rest), len(text),
                                                   0x4E4F534A) + text + rest)
    scene, messages = load_quiet(tmp_path / "odd.glb")
    assert len(messages) == 1 and "'odd' has alphaMode 'ADDITIVE'" in messages[0]
    assert scene.nodes[0].material.alpha_mode == "opaque" and scene.nodes[0].mesh.num_triangles == 12
    assert wr.Mesh.load(tmp_path / "odd.glb").num_triangles == 12
