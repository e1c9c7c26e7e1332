"""Asset files as scenes (wgraster.assets): glTF / GLB hierarchies with shared geometry, PBR and
MTL materials, vertex and face colours, texture orientation, a file's cameras and lights, the
warnings for what is not read, and clear errors for bad files. Fixtures are made here, with
trimesh or as hand-written glTF JSON."""

from __future__ import annotations

import base64
import io
import json
import math
import warnings

import numpy as np
import pytest
import trimesh
from analytic import srgb_encode
from PIL import Image

import wgraster as wr
from wgraster.materials import phong_from_pbr
from wgraster.scene import srgb_colors

T = trimesh.transformations


def pbr(name: str, rgba, metallic: float = 0.0, roughness: float = 1.0, **extra):
    """A trimesh PBR material (its colours are bytes)."""
    return trimesh.visual.material.PBRMaterial(name=name, baseColorFactor=rgba, metallicFactor=metallic,
                                               roughnessFactor=roughness, **extra)


def with_material(mesh: trimesh.Trimesh, material) -> trimesh.Trimesh:
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    return mesh


def hierarchy() -> trimesh.Scene:
    """A red box at x = 1 with a green sphere on top (its child), the same sphere again at
    x = -1, and a group at z = -2 holding a second instance of the box (rotated)."""
    s = trimesh.Scene()
    box = with_material(trimesh.creation.box(), pbr("red", [255, 0, 0, 255]))
    sphere = with_material(trimesh.creation.icosphere(subdivisions=2, radius=0.5), pbr("green", [0, 255, 0, 255]))
    s.add_geometry(box, node_name="box", geom_name="box", transform=T.translation_matrix([1, 0, 0]))
    s.add_geometry(sphere, node_name="top", geom_name="sphere", parent_node_name="box",
                   transform=T.translation_matrix([0, 1, 0]))
    s.add_geometry(sphere, node_name="left", geom_name="sphere", transform=T.translation_matrix([-1, 0, 0]))
    s.graph.update(frame_from="world", frame_to="back", matrix=T.translation_matrix([0, 0, -2]))
    s.add_geometry(box, node_name="back_box", geom_name="box", parent_node_name="back",
                   transform=T.rotation_matrix(0.3, [0, 1, 0]))
    return s


EXPECTED_WORLD = {
    "box": T.translation_matrix([1, 0, 0]),
    "top": T.translation_matrix([1, 1, 0]),
    "left": T.translation_matrix([-1, 0, 0]),
    "back": T.translation_matrix([0, 0, -2]),
    "back_box": T.translation_matrix([0, 0, -2]) @ T.rotation_matrix(0.3, [0, 1, 0]),
}


@pytest.fixture
def scene_glb(tmp_path):
    path = tmp_path / "scene.glb"
    hierarchy().export(path)
    return path


# -- hand-written glTF -----------------------------------------------------------------------


def png_bytes(image: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(image).save(out, format="PNG")
    return out.getvalue()


def write_gltf(path, *, attributes: dict[str, np.ndarray], indices: np.ndarray, nodes: list[dict],
               materials: list[dict] | None = None, images: list[bytes] = (), **extra) -> None:
    """A .gltf file with one mesh (one primitive of the given float32 attributes, material 0
    when there are materials) and an embedded buffer and images."""
    blobs, views, accessors, attrs = [], [], [], {}
    offset = 0
    for name, a in [*attributes.items(), ("indices", indices)]:
        a = np.ascontiguousarray(a, dtype=np.uint32 if name == "indices" else np.float32)
        data = a.tobytes()
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data)})
        acc = {"bufferView": len(views) - 1, "count": len(a.reshape(len(a), -1)) if name != "indices" else a.size,
               "componentType": 5125 if name == "indices" else 5126,
               "type": "SCALAR" if name == "indices" else f"VEC{a.shape[1]}"}
        if name == "POSITION":
            acc["min"], acc["max"] = a.min(0).tolist(), a.max(0).tolist()
        accessors.append(acc)
        if name != "indices":
            attrs[name] = len(accessors) - 1
        blobs.append(data)
        offset += len(data)
    prim = {"attributes": attrs, "indices": len(accessors) - 1, "mode": 4}
    if materials:
        prim["material"] = 0
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [i for i, n in enumerate(nodes)
                                                                           if not n.pop("child", False)]}],
           "nodes": nodes, "meshes": [{"name": "quad", "primitives": [prim]}], "accessors": accessors,
           "bufferViews": views,
           "buffers": [{"byteLength": offset,
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(b"".join(blobs)).decode()}]}
    if materials:
        doc["materials"] = materials
    if images:
        doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(b).decode()} for b in images]
        doc["textures"] = [{"source": i} for i in range(len(images))]
    doc.update(extra)
    path.write_text(json.dumps(doc))


# a unit quad in the z = 0 plane facing +z; glTF uvs: (0, 0) is the image's top-left corner,
# here at the quad's top-left (x = -1, y = +1)
QUAD = {"POSITION": np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32),
        "TEXCOORD_0": np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)}
QUAD_FACES = np.array([0, 1, 2, 0, 2, 3])


def quad_gltf(path, nodes=None, **extra) -> None:
    write_gltf(path, attributes=extra.pop("attributes", QUAD), indices=QUAD_FACES,
               nodes=nodes or [{"name": "quad", "mesh": 0}], **extra)


def asset_warnings(record) -> list[str]:
    return [str(w.message) for w in record if issubclass(w.category, wr.AssetWarning)]


# -- hierarchy, sharing, ids ------------------------------------------------------------------


def test_glb_hierarchy_names_parents_world_transforms_and_shared_meshes(scene_glb):
    scene = wr.Scene.load(scene_glb)
    assert [n.name for n in scene.nodes] == ["box", "top", "left", "back", "back_box"]
    assert scene.node("top").parent is scene.node("box")
    assert scene.node("back_box").parent is scene.node("back")
    assert scene.node("back").mesh is None
    for name, world in EXPECTED_WORLD.items():
        np.testing.assert_allclose(scene.node(name).world_transform(), world, atol=1e-12)
    # one Mesh (one upload) per geometry, one Material per file material
    assert scene.node("top").mesh is scene.node("left").mesh
    assert scene.node("box").mesh is scene.node("back_box").mesh
    assert scene.node("top").material is scene.node("left").material
    assert len({id(n.mesh) for n in scene.nodes if n.mesh is not None}) == 2
    with pytest.raises(KeyError, match="'box', 'top', 'left'"):
        scene.node("missing")


def test_from_trimesh_reads_the_same_graph():
    scene = wr.Scene.from_trimesh(hierarchy())
    assert sorted(n.name for n in scene.nodes) == sorted(EXPECTED_WORLD)
    for name, world in EXPECTED_WORLD.items():
        np.testing.assert_allclose(scene.node(name).world_transform(), world, atol=1e-12)
    assert scene.node("top").mesh is scene.node("left").mesh
    assert scene.node("box").material.shading == "pbr"


def test_pbr_factors_and_the_phong_mapping(tmp_path):
    path = tmp_path / "m.gltf"
    quad_gltf(path, materials=[{"name": "gold", "doubleSided": True, "emissiveFactor": [0.5, 0.25, 0],
                                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2}},
                                "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.6, 0.2, 1],
                                                         "metallicFactor": 0.8, "roughnessFactor": 0.3}}],
              extensionsUsed=["KHR_materials_emissive_strength"])
    m = wr.Scene.load(path).node("quad").material
    assert (m.shading, m.color, m.metallic, m.roughness, m.double_sided) == ("pbr", (0.9, 0.6, 0.2), 0.8, 0.3, True)
    assert m.emission == (1.0, 0.5, 0.0)
    p = wr.Scene.load(path, shading="phong").node("quad").material
    assert p == phong_from_pbr(m, "phong")


def test_ids_name_the_node_and_its_own_faces_and_base_colours_are_analytic(scene_glb, renderer):
    scene = wr.Scene.load(scene_glb)
    scene.add(wr.DirectionalLight(direction=(0, 0, -1), intensity=math.pi))     # N.L = 1 on the front faces
    cam = wr.Camera.orthographic_look_at((0, 0.5, 10), (0, 0.5, 0), height_extent=4, width=96, height=64,
                                         near=1, far=20)
    frame = renderer.render(scene, cam)
    ids, tris = frame.instance_id, frame.triangle_id
    hit = ids >= 0
    assert {scene.nodes[i].name for i in np.unique(ids[hit])} == {"box", "top", "left", "back_box"}
    # every hit pixel's ray (orthographic: straight down -z) crosses the named face of the node's
    # mesh, to within the 1/256 px vertex snapping
    ys, xs = np.nonzero(hit)
    p = np.stack([(xs + 0.5) / 96 * 6 - 3, 2.5 - (ys + 0.5) / 64 * 4], 1)
    for i in np.unique(ids[hit]):
        node = scene.nodes[i]
        sel = ids[ys, xs] == i
        faces = tris[ys[sel], xs[sel]]
        assert faces.max() < node.mesh.num_triangles
        m = node.world_transform()
        tri = (node.mesh.positions[node.mesh.faces[faces]].astype(np.float64) @ m[:3, :3].T + m[:3, 3])[..., :2]
        q = p[sel]
        for k in range(3):      # the pixel centre lies on the inner side of each (counter-clockwise) edge
            a, b = tri[:, k], tri[:, (k + 1) % 3]
            edge = b - a
            side = (edge[:, 0] * (q - a)[:, 1] - edge[:, 1] * (q - a)[:, 0]) / np.linalg.norm(edge, axis=1)
            assert side.min() > -1e-3, node.name
    # the box's front face, head-on: f = (1 - F) base / pi + F D Vis with F = 0.04, D = 1 / pi,
    # Vis = 1 / 4 at roughness 1, times E = pi (glTF Appendix B)
    front = frame.color[38:42, 62:66, :3].reshape(-1, 3).astype(int)
    assert (ids[38:42, 62:66] == scene.nodes.index(scene.node("box"))).all()
    expected = srgb_encode(0.96 * np.array([1.0, 0.0, 0.0]) + 0.04 / 4)
    assert np.abs(front - expected).max() <= 2


# -- textures ---------------------------------------------------------------------------------


def test_texture_orientation_marked_corner(tmp_path, renderer):
    image = np.full((16, 16, 3), 255, np.uint8)
    image[:4, :4] = (255, 0, 0)                     # rows 0..3 = the image's top: its top-left corner
    path = tmp_path / "tex.gltf"
    quad_gltf(path, images=[png_bytes(image)],
              materials=[{"name": "marked",
                          "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}}])
    scene = wr.Scene.load(path)
    m = scene.node("quad").material
    assert m.texture is not None and m.texture.srgb
    scene.add(wr.AmbientLight(intensity=1.0))      # PBR ambient: c_diff = the texel
    cam = wr.Camera.orthographic_look_at((0, 0, 5), (0, 0, 0), height_extent=2, width=32, height=32, near=1, far=10)
    color = renderer.render(scene, cam).color[..., :3].astype(int)
    corners = {"top-left": color[1:4, 1:4], "top-right": color[1:4, -4:-1], "bottom-left": color[-4:-1, 1:4],
               "bottom-right": color[-4:-1, -4:-1]}
    red = {k: bool(np.all((v[..., 0] - v[..., 1]) > 60)) for k, v in corners.items()}
    assert red == {"top-left": True, "top-right": False, "bottom-left": False, "bottom-right": False}


def test_texture_slots_colour_spaces_scale_and_strength(tmp_path):
    tex = png_bytes(np.full((4, 4, 3), 128, np.uint8))
    path = tmp_path / "maps.gltf"
    quad_gltf(path, images=[tex, tex],
              materials=[{"name": "maps", "normalTexture": {"index": 1, "scale": 0.5},
                          "occlusionTexture": {"index": 1, "strength": 0.25}, "emissiveTexture": {"index": 0},
                          "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                   "metallicRoughnessTexture": {"index": 1}}}],
              samplers=[{"wrapS": 33071, "wrapT": 33071, "magFilter": 9728, "minFilter": 9728}])
    doc = json.loads(path.read_text())
    doc["textures"][1]["sampler"] = 0
    path.write_text(json.dumps(doc))
    m = wr.Scene.load(path).node("quad").material
    assert (m.texture.srgb, m.emission_map.srgb) == (True, True)
    assert not any(t.srgb for t in (m.normal_map, m.metallic_roughness_map, m.occlusion_map))
    assert (m.normal_scale, m.occlusion_strength) == (0.5, 0.25)
    assert (m.normal_map.wrap, m.normal_map.filter) == ("clamp", "nearest")
    assert (m.texture.wrap, m.texture.filter) == ("repeat", "trilinear")


# -- cameras and lights -----------------------------------------------------------------------


def quaternion(axis, angle: float) -> list[float]:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return [*(axis * math.sin(angle / 2)).tolist(), math.cos(angle / 2)]


def test_file_cameras_give_the_expected_k_and_pose(tmp_path):
    path = tmp_path / "cams.gltf"
    rot = quaternion([0, 1, 0], 0.4)
    quad_gltf(path, nodes=[{"name": "quad", "mesh": 0},
                           {"name": "rig", "translation": [0, 1, 0], "children": [2]},
                           {"name": "persp", "camera": 0, "translation": [0.5, 0, 6], "rotation": rot, "child": True},
                           {"name": "ortho", "camera": 1, "translation": [0, 0, 4]}],
              cameras=[{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.5, "znear": 0.1,
                                                                "zfar": 50}},
                       {"type": "orthographic", "orthographic": {"xmag": 3, "ymag": 2, "znear": 0.5, "zfar": 9}}])
    scene = wr.Scene.load(path)
    assert [c.name for c in scene.cameras] == ["persp", "ortho"]
    cam = scene.cameras[0].camera(640, 480)
    f = 240 / math.tan(0.35)
    np.testing.assert_allclose(cam.intrinsics, [[f, 0, 319.5], [0, f, 239.5], [0, 0, 1]], atol=1e-9)
    pose = T.translation_matrix([0, 1, 0]) @ T.translation_matrix([0.5, 0, 6]) @ T.rotation_matrix(0.4, [0, 1, 0])
    np.testing.assert_allclose(cam.to_dict()["cam_to_world_opengl"], pose, atol=1e-12)
    assert (cam.near, cam.far) == (0.1, 50)
    assert scene.cameras[0].camera().width == 720        # 480 rows at the file's aspect ratio 1.5
    ortho = scene.cameras[1].camera(300, 200)
    assert ortho.orthographic and (ortho.near, ortho.far) == (0.5, 9)
    # the view box is 2 ymag high and (image aspect) x that wide, centred on the node
    corner = ortho.projection_matrix @ ortho.view_matrix @ np.array([3, 2, 0, 1.0])
    np.testing.assert_allclose(corner[:2], [1, 1], atol=1e-12)


def test_infinite_perspective_gets_a_far_plane_behind_the_scene(tmp_path):
    path = tmp_path / "inf.gltf"
    quad_gltf(path, nodes=[{"name": "quad", "mesh": 0}, {"name": "eye", "camera": 0, "translation": [0, 0, 5]}],
              cameras=[{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05}}])
    cam = wr.Scene.load(path).cameras[0].camera(64, 48)
    assert cam.far >= 5 + math.sqrt(2)
    assert cam.near == 0.05


def test_punctual_lights_in_gltf_units(tmp_path):
    path = tmp_path / "lights.gltf"
    lights = [{"type": "directional", "intensity": 3, "color": [1, 0.5, 0.25], "name": "sun"},
              {"type": "point", "intensity": 40, "range": 10, "name": "bulb"},
              {"type": "spot", "intensity": 20, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}]
    down = quaternion([1, 0, 0], -math.pi / 2)          # -z turned to -y
    quad_gltf(path, nodes=[{"name": "quad", "mesh": 0},
                           {"name": "sun", "rotation": down, "extensions": {"KHR_lights_punctual": {"light": 0}}},
                           {"name": "bulb", "translation": [1, 2, 3],
                            "extensions": {"KHR_lights_punctual": {"light": 1}}},
                           {"name": "spot", "translation": [0, 4, 0], "rotation": down,
                            "extensions": {"KHR_lights_punctual": {"light": 2}}}],
              extensionsUsed=["KHR_lights_punctual"], extensions={"KHR_lights_punctual": {"lights": lights}})
    with pytest.warns(wr.AssetWarning, match="'bulb' has range 10") as record:
        scene = wr.Scene.load(path)
    assert len(asset_warnings(record)) == 1
    sun, bulb, spot = scene.lights
    assert isinstance(sun, wr.DirectionalLight) and sun.intensity == 3 and sun.color == (1, 0.5, 0.25)
    np.testing.assert_allclose(sun.direction, (0, -1, 0), atol=1e-12)
    assert isinstance(bulb, wr.PointLight) and bulb.falloff and bulb.intensity == 40
    np.testing.assert_allclose(bulb.position, (1, 2, 3))
    assert isinstance(spot, wr.SpotLight) and spot.intensity == 20
    np.testing.assert_allclose((spot.inner_angle, spot.outer_angle), np.degrees([0.2, 0.5]))
    np.testing.assert_allclose(spot.direction, (0, -1, 0), atol=1e-12)


# -- warnings for what is not read -------------------------------------------------------------


def test_each_unsupported_feature_gets_one_warning_naming_it(tmp_path):
    path = tmp_path / "odd.gltf"
    texture = {"index": 0, "texCoord": 1, "extensions": {"KHR_texture_transform": {"offset": [0.5, 0]}}}
    quad_gltf(path, attributes={**QUAD, "TEXCOORD_1": QUAD["TEXCOORD_0"]},
              images=[png_bytes(np.zeros((2, 2, 3), np.uint8))],
              materials=[{"name": "shifted", "pbrMetallicRoughness": {"baseColorTexture": texture}}],
              extensionsUsed=["KHR_texture_transform", "EXT_made_up"])
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        wr.Scene.load(path)
    messages = asset_warnings(record)
    assert len(messages) == 4, messages
    for needle in ("KHR_texture_transform", "EXT_made_up", "TEXCOORD_1", "shifted (baseColorTexture)"):
        assert sum(needle in m for m in messages) == 1, (needle, messages)
    assert all(str(path) in m for m in messages)


def test_transparency_is_read_without_a_warning(tmp_path):
    path = tmp_path / "glass.gltf"
    quad_gltf(path, materials=[{"name": "glass", "alphaMode": "BLEND",
                                "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.3]}}])
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        glass = wr.Scene.load(path).node("quad").material
    assert asset_warnings(record) == []
    assert (glass.opacity, glass.alpha_mode) == (0.3, "blend")      # tests/test_asset_alpha.py: the rest


def test_a_required_extension_that_is_not_read_is_an_error(tmp_path):
    path = tmp_path / "draco.gltf"
    quad_gltf(path, extensionsUsed=["KHR_draco_mesh_compression"], extensionsRequired=["KHR_draco_mesh_compression"])
    with pytest.raises(ValueError, match=f"{path} requires .*KHR_draco_mesh_compression"):
        wr.Scene.load(path)


# -- OBJ / MTL, PLY colours -------------------------------------------------------------------


@pytest.fixture
def obj_files(tmp_path):
    """Two triangles with uvs, each its own MTL material."""
    (tmp_path / "scene.obj").write_text(
        "mtllib scene.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "usemtl brick\nf 1/1 2/2 3/3\nusemtl glass\nf 1/1 3/3 4/4\n")
    (tmp_path / "scene.mtl").write_text(
        "newmtl brick\nKd 0.6 0.3 0.1\nKs 0.2 0.2 0.2\nNs 40\nKe 0.1 0 0\nmap_Kd bricks.png\n"
        "map_Bump -bm 0.2 bump.png\n"
        "newmtl glass\nKd 0.2 0.4 0.8\nd 0.4\nillum 1\n")
    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(tmp_path / "bricks.png")
    Image.fromarray(np.full((4, 4), 100, np.uint8)).save(tmp_path / "bump.png")
    return tmp_path


def test_obj_mtl_fields(obj_files):
    scene = wr.Scene.load(obj_files / "scene.obj")
    brick, glass = scene.node("brick").material, scene.node("glass").material
    assert (brick.shading, brick.color, brick.kd, brick.ks, brick.specular, brick.shininess) == \
        ("phong", (0.6, 0.3, 0.1), 1.0, 1.0, (0.2, 0.2, 0.2), 40.0)
    assert brick.emission == (0.1, 0.0, 0.0)
    assert brick.texture.srgb and not brick.bump_map.srgb and brick.bump_strength == 0.2
    assert glass.color == (0.2, 0.4, 0.8) and glass.ks == 0.0      # illum 1: no highlight
    assert (glass.opacity, glass.alpha_mode, brick.opacity, brick.alpha_mode) == (0.4, "blend", 1.0, None)


def test_obj_colour_under_a_known_light_and_ply_colours(obj_files, tmp_path, renderer):
    box = trimesh.creation.box()
    front = np.flatnonzero(box.face_normals[:, 2] > 0.5)          # the two triangles facing +z
    colors = np.tile([[128, 128, 128, 255]], (12, 1))
    colors[front] = [[255, 0, 0, 255], [0, 128, 255, 255]]
    box.visual.face_colors = colors
    box.export(tmp_path / "faces.ply")
    ply = wr.Scene.load(tmp_path / "faces.ply")
    mesh = ply.nodes[0].mesh
    assert mesh.num_triangles == 12
    expected = srgb_colors(box.visual.face_colors)
    np.testing.assert_array_equal(mesh.colors[mesh.faces], np.repeat(expected[:, None], 3, axis=1))
    assert ply.nodes[0].material.color == (1.0, 1.0, 1.0) and ply.nodes[0].material.kd == 1.0

    scene = wr.Scene.load(obj_files / "scene.obj", shading="flat")
    scene.node("glass").material.alpha_mode = "opaque"     # its d 0.4 ignored: the pixels show Kd alone
    scene.node("brick").material.texture = None
    scene.node("brick").material.bump_map = None
    scene.add(ply.nodes[0])
    ply.nodes[0].transform = wr.translate(3, 0, 0)
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    cam = wr.Camera.orthographic_look_at((1, 0, 5), (1, 0, 0), height_extent=3, width=96, height=48, near=1, far=9)
    color = renderer.render(scene, cam).color[..., :3].astype(int)
    # N.L = 1, no ambient light, the glass's illum 1 has no highlight: its pixels are Kd
    glass = color[11:15, 19:23].reshape(-1, 3)     # in the quad's upper-left triangle
    assert np.abs(glass - srgb_encode(np.array([0.2, 0.4, 0.8]))).max() <= 2
    # the PLY box's front face: white, kd 1, under a unit light: the face's colour as stored
    face = color[20:28, 76:84].reshape(-1, 1, 3)
    near = np.abs(face - np.array([[255, 0, 0], [0, 128, 255]])).max(axis=2) <= 2
    assert near.any(axis=1).all()       # each pixel shows one of the two face colours
    assert near.any(axis=0).all()       # and both show


def test_ply_vertex_colours_are_srgb_and_gltf_colour_0_linear(tmp_path):
    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([[255, 0, 0, 255], [0, 128, 255, 255]], (4, 1))
    box.export(tmp_path / "v.ply")
    box.export(tmp_path / "v.glb")
    ply = wr.Mesh.load(tmp_path / "v.ply")
    glb = wr.Mesh.load(tmp_path / "v.glb")
    srgb = srgb_colors(box.visual.vertex_colors)
    # the crease split copies each corner thrice; every copy keeps its source vertex's colour
    for mesh, expected in ((ply, srgb[:, :3]), (glb, box.visual.vertex_colors[:, :3] / 255)):
        src = [int(np.flatnonzero(np.all(box.vertices == p, axis=1))[0]) for p in mesh.positions]
        np.testing.assert_allclose(mesh.colors[:, :3], expected[src], atol=1e-6)


def test_alpha_in_colours_is_kept_without_a_warning(tmp_path):
    """A PLY's RGBA bytes (sRGB colour, linear alpha k / 255) and a glb's COLOR_0 VEC4
    (linear) keep their alpha in Mesh.colors, and load without a warning."""
    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([[10, 20, 30, 100], [200, 100, 50, 255]], (4, 1))
    box.export(tmp_path / "a.ply")
    box.export(tmp_path / "a.glb")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ply = wr.Scene.load(tmp_path / "a.ply").nodes[0].mesh
        glb = wr.Mesh.load(tmp_path / "a.glb")
    rgba = box.visual.vertex_colors
    for mesh, expected in ((ply, srgb_colors(rgba)), (glb, rgba / 255)):
        src = [int(np.flatnonzero(np.all(box.vertices == p, axis=1))[0]) for p in mesh.positions]
        np.testing.assert_allclose(mesh.colors, expected[src], atol=1e-6)
        assert sorted(set(np.round(mesh.colors[:, 3], 6))) == [round(100 / 255, 6), 1.0]


# -- Mesh.load ------------------------------------------------------------------------------------


def test_mesh_load_refuses_a_scene_and_places_a_single_mesh(scene_glb, tmp_path):
    with pytest.raises(ValueError, match="holds 4 meshes or mesh instances.*Scene.load"):
        wr.Mesh.load(scene_glb)
    with pytest.raises(ValueError, match="Scene.from_trimesh"):
        wr.Mesh.from_trimesh(hierarchy())
    one = trimesh.Scene()
    one.add_geometry(trimesh.creation.box(), node_name="b", transform=T.translation_matrix([5, 0, 0]))
    one.export(tmp_path / "one.glb")
    mesh = wr.Mesh.load(tmp_path / "one.glb")
    np.testing.assert_allclose(mesh.positions.mean(0), (5, 0, 0), atol=1e-6)


def test_file_normals_are_kept(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=1)
    normals = np.asarray(sphere.vertex_normals) * -1        # unusual on purpose: computed ones would differ
    write_gltf(tmp_path / "n.gltf", attributes={"POSITION": sphere.vertices, "NORMAL": normals},
               indices=sphere.faces.reshape(-1), nodes=[{"name": "s", "mesh": 0}])
    mesh = wr.Mesh.load(tmp_path / "n.gltf")
    np.testing.assert_allclose(mesh.normals, normals, atol=1e-6)
    assert not np.allclose(wr.Mesh.load(tmp_path / "n.gltf", smooth=False).normals[:len(normals)], normals)


# -- bad input ----------------------------------------------------------------------------------


def test_truncated_and_corrupt_files_name_the_file(scene_glb, tmp_path):
    data = scene_glb.read_bytes()
    cut = tmp_path / "cut.glb"
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(ValueError, match=f"{cut}.*truncated"):
        wr.Scene.load(cut)
    junk = tmp_path / "junk.glb"
    junk.write_bytes(b"not a glb at all, just text" * 4)
    with pytest.raises(ValueError, match=str(junk)):
        wr.Scene.load(junk)
    bad_json = tmp_path / "bad.gltf"
    bad_json.write_text('{"asset": {"version": "2.0"}, "nodes": [')
    with pytest.raises(ValueError, match=str(bad_json)):
        wr.Scene.load(bad_json)
    ply = tmp_path / "cut.ply"
    trimesh.creation.box().export(ply)
    ply.write_bytes(ply.read_bytes()[:-40])
    with pytest.raises(ValueError, match=str(ply)):
        wr.Scene.load(ply)


def test_missing_textures_name_the_file_and_the_texture(obj_files, tmp_path):
    (obj_files / "bump.png").unlink()
    with pytest.raises(FileNotFoundError, match=r"scene.obj: texture bump.png named by scene.mtl \(map_Bump\)"):
        wr.Scene.load(obj_files / "scene.obj")
    (obj_files / "scene.mtl").unlink()
    with pytest.raises(FileNotFoundError, match="material library scene.mtl not found"):
        wr.Scene.load(obj_files / "scene.obj")
    path = tmp_path / "ext.gltf"
    quad_gltf(path, materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    doc = json.loads(path.read_text())
    doc["images"], doc["textures"] = [{"uri": "textures/albedo.png"}], [{"source": 0}]
    path.write_text(json.dumps(doc))
    with pytest.raises(FileNotFoundError, match=f"{path}: texture image textures/albedo.png"):
        wr.Scene.load(path)


def test_a_file_without_triangles_is_refused(tmp_path):
    cloud = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).random((10, 3))).export(cloud)
    for load in (wr.Scene.load, wr.Mesh.load):
        with pytest.raises(ValueError, match=f"{cloud}: holds no triangles"):
            load(cloud)


def test_an_undecodable_texture_names_the_material(tmp_path):
    path = tmp_path / "junk.gltf"
    quad_gltf(path, images=[b"definitely not a PNG"],
              materials=[{"name": "broken", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    with pytest.raises(ValueError, match=f"{path}: the baseColorTexture image of material 'broken'"):
        wr.Scene.load(path)


def test_malformed_gltf_json_names_the_file(tmp_path):
    path = tmp_path / "bad_camera.gltf"
    quad_gltf(path, nodes=[{"name": "quad", "mesh": 0}, {"name": "eye", "camera": 3}])
    with pytest.raises(ValueError, match=f"{path}: malformed glTF"):
        wr.Scene.load(path)


def test_up_axis_is_the_files_or_the_given_one(scene_glb, obj_files):
    np.testing.assert_array_equal(wr.Scene.load(scene_glb).up, (0, 1, 0))            # glTF: +y by its spec
    np.testing.assert_array_equal(wr.Scene.load(obj_files / "scene.obj", up=(0, 0, 1)).up, (0, 0, 1))
