"""Custom compute passes in the frame plan, shader variants, typed buffer reads and per-pass
timings (wgraster/kernels.py): the two worked examples against NumPy computations of the same
thing on the read-back inputs, a copied built-in pass against the built-in one, a broken one
reported pixel by pixel, and bad kernels refused with errors that name the fault."""

from __future__ import annotations

import contextlib
import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import wgraster as wr
from wgraster.config import FrameConfig
from wgraster.kernels import apply_variants, insert_passes, shader_variants
from wgraster.layouts import CHUNK_STRIDE
from wgraster.plan import Bind, Clear, Dispatch, PlanError, build_plan
from wgraster.resources import BUFFERS
from wgraster.shaders import SHADER_DIR, ShaderCompileError, ShaderError

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def load_example(name: str):
    """The script ``examples/<name>.py`` as a module (examples/ is not a package)."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@contextlib.contextmanager
def passes(renderer: wr.Renderer, *ps: wr.Pass):
    """The session renderer with custom passes ``ps`` for the block's frames only."""
    for p in ps:
        renderer.add_pass(p)
    try:
        yield renderer
    finally:
        for p in ps:
            if p.name in [q.name for q in renderer.passes]:
                renderer.remove_pass(p.name)


def wgsl_const(path: Path, name: str) -> float:
    return float(re.search(rf"const {name}: f32 = ([\d.]+);", path.read_text()).group(1))


# -- the worked examples -------------------------------------------------------------------

def test_outline_example_matches_numpy_on_the_read_back_ids(renderer):
    """examples/outline.py: the node buffer of its first pass is the instance_id output, its
    edges are NumPy's window test on that output, and the colour changes exactly there."""
    ex = load_example("outline")
    scene, camera = ex.scene()
    camera = wr.Camera(camera.view_matrix, camera.projection_matrix, 200, 125, camera.near, camera.far)
    width, color = 2, (0.02, 0.5, 0.04, 1.0)
    plain = renderer.render(scene, camera)
    with passes(renderer, *ex.outline_passes(width, color)):
        frame = renderer.render(scene, camera, read=["nodes", "edges", "vis"], profile=True)
    ids = plain.instance_id
    np.testing.assert_array_equal(frame.instance_id, ids)
    np.testing.assert_array_equal(frame.buffers["nodes"], ids)
    h, w = ids.shape
    pad = np.pad(ids, width, constant_values=-2)          # outside the image: never "another node"
    edge = np.zeros_like(ids, bool)
    for dy in range(-width, width + 1):
        for dx in range(-width, width + 1):
            other = pad[width + dy:width + dy + h, width + dx:width + dx + w]
            edge |= (other != -2) & (other != ids)
    edge &= ids >= 0
    assert frame.buffers["edges"].dtype == np.uint32 and frame.buffers["edges"].shape == (h, w)
    np.testing.assert_array_equal(frame.buffers["edges"], edge)
    assert 0.02 < edge.mean() < 0.3
    want = plain.color.copy()
    want[edge] = np.round(np.array(color) * 255)
    np.testing.assert_array_equal(frame.color, want)
    # the visibility buffer, typed: (H, W) of (~triangle id, ~depth key), 0 = background
    vis = frame.buffers["vis"]
    assert vis.shape == (h, w, 2) and vis.dtype == np.uint32
    np.testing.assert_array_equal(vis[..., 1] == 0, ids < 0)
    # timed like the built-in passes, by name, in plan order
    names = list(frame.timings)
    assert names.index("shade") < names.index("outline_nodes") < names.index("outline")


def toon_reference(frame: wr.Frame, scene: wr.Scene, material: wr.Material, forward: np.ndarray) -> np.ndarray:
    """examples/toon_lighting.wgsl's model in NumPy, from the frame's normals (one material,
    directional lights, a parallel camera looking along ``forward``)."""
    wgsl = EXAMPLES / "toon_lighting.wgsl"
    bands, cutoff = wgsl_const(wgsl, "TOON_BANDS"), wgsl_const(wgsl, "TOON_SPECULAR")
    n = frame.normal.astype(np.float64)
    v = -forward / np.linalg.norm(forward)
    color = np.array(material.color)
    ambient = sum(np.array(li.color) * li.intensity for li in scene.lights if isinstance(li, wr.AmbientLight))
    out = np.broadcast_to(material.ka * color * ambient, n.shape).copy()
    for li in scene.lights:
        if isinstance(li, wr.DirectionalLight):
            d = np.asarray(li.direction, np.float64)
            lv = -d / np.linalg.norm(d)
            ndl = n @ lv
            r = 2 * ndl[..., None] * n - lv
            diffuse = np.where(ndl > 0, np.ceil(ndl * bands) / bands, 0)
            spec = np.where((ndl > 0) & (r @ v > cutoff), 1.0, 0.0)
            out += (material.kd * color * diffuse[..., None] + material.ks * np.array(material.specular)
                    * spec[..., None]) * np.array(li.color) * li.intensity
    return out


def test_toon_example_is_its_model_computed_in_numpy(renderer):
    """examples/toon_lighting.wgsl replacing the `lighting` module: the variant's linear colour
    is the toon model evaluated in NumPy on the read-back normals (but for the rare pixels
    whose N.L lies within rounding of a band edge), and it differs from the built-in frame."""
    ex = load_example("toon")
    scene = wr.Scene()
    material = wr.Material(color=(0.8, 0.4, 0.2), ka=0.3, kd=0.7, ks=0.5, shininess=30)
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=4)), material=material)
    scene.add(wr.DirectionalLight(direction=(0.5, -0.7, -0.6), intensity=0.9))
    scene.add(wr.DirectionalLight(direction=(-0.6, -0.2, -0.4), intensity=0.3))
    scene.add(wr.AmbientLight(intensity=0.2))
    camera = wr.Camera.orthographic_look_at((0.3, 0.4, 5), (0, 0, 0), height_extent=2.4, width=96, height=96)
    cmp = renderer.compare(scene, camera, {"lighting": ex.TOON}, outputs=("color_linear", "normal"))
    np.testing.assert_array_equal(cmp.variant.normal, cmp.builtin.normal)    # only the lighting changed
    covered = np.any(cmp.variant.normal != 0, axis=-1)
    got = cmp.variant.color_linear[..., :3]
    want = toon_reference(cmp.variant, scene, material, camera.forward)
    close = np.all(np.abs(got - want) < 1e-5, axis=-1)
    assert covered.sum() > 3000
    assert (~close & covered).sum() <= 3, np.argwhere(~close & covered)[:5]
    assert cmp.differing["color_linear"] > covered.sum() // 2 and not cmp.identical
    assert cmp.differing["normal"] == 0
    assert renderer.variants == {}      # compare's variants were for its frame only


# -- swapping a built-in pass -------------------------------------------------------------

def quad_scene() -> tuple[wr.Scene, wr.Camera]:
    """Two large triangles covering a 64 x 48 image (rasterized by raster_tile)."""
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0.0]]),
                                  np.array([[0, 1, 2], [0, 2, 3]])), material=wr.Material(shading="flat"))
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    return scene, wr.Camera.orthographic_look_at((0, 0, 3), (0, 0, 0), height_extent=2.0, width=64, height=48)


def test_a_copied_built_in_pass_gives_identical_bytes(renderer, tmp_path):
    copy = tmp_path / "raster_tile.wgsl"
    copy.write_text((SHADER_DIR / "raster_tile.wgsl").read_text() + "\n// a copy\n")
    compiled = renderer.pipelines.compiled
    scene, camera = quad_scene()
    cmp = renderer.compare(scene, camera, {"raster_tile": copy}, outputs=wr.OUTPUTS)
    assert renderer.pipelines.compiled > compiled       # the copy was compiled, not the built-in reused
    assert cmp.identical and set(cmp.differing) == set(wr.OUTPUTS) and not any(cmp.differing.values())
    assert cmp.builtin.color.tobytes() == cmp.variant.color.tobytes()


def test_a_broken_variant_is_reported_with_its_differing_pixels(renderer, tmp_path):
    """A raster_tile that forgets the bottom strip (4 rows) of every tile: exactly those pixels
    of the quad lose their triangle."""
    source = (SHADER_DIR / "raster_tile.wgsl").read_text()
    assert source.count("write_strip(x, y0 + 3 * STRIP, b3, base);") == 1
    broken = tmp_path / "raster_tile_broken.wgsl"
    broken.write_text(source.replace("write_strip(x, y0 + 3 * STRIP, b3, base);", ""))
    scene, camera = quad_scene()
    cmp = renderer.compare(scene, camera, {"raster_tile": broken}, outputs=("color", "triangle_id"))
    rows = (np.arange(camera.height) % 16) >= 12
    expected = np.broadcast_to(rows[:, None], cmp.mask.shape) & (cmp.builtin.triangle_id >= 0)
    assert expected.sum() == 4 * 3 * 64           # three tile rows, four rows each, all covered
    np.testing.assert_array_equal(cmp.mask, expected)
    assert cmp.differing == {"color": int(expected.sum()), "triangle_id": int(expected.sum())}
    assert "768 pixels differ" in repr(cmp)


def test_a_variant_must_declare_the_built_in_bindings():
    """A variant is checked against the bindings the plan makes, before anything runs."""
    config = FrameConfig(width=32, height=16, vis64=True, num_vertices=3, num_triangles=1,
                         outputs=frozenset({"out_color"}))
    text = (SHADER_DIR / "bin_scan.wgsl").read_text().replace("tile_queue", "tile_queues")
    with pytest.raises(PlanError, match=r"pass bin_scan with <bin_scan variant> \(defines \[\]\) must declare the "
                                        r"built-in pass's bindings: it lacks \['tile_queue'\] and adds "
                                        r"\['tile_queues'\]"):
        apply_variants(build_plan(config), shader_variants({"bin_scan": text}))
    with pytest.raises(ValueError, match="no built-in pass or shared module 'raster'.*raster_tile.*lighting"):
        shader_variants({"raster": "x.wgsl"})


# -- the plan: where custom passes go, what they bind ----------------------------------------

AREA_WGSL = """
#import types
#import dispatch
@group(0) @binding(0) var<uniform> chunk: Chunk;
@group(0) @binding(1) var<storage, read> faces: array<u32>;
@group(0) @binding(2) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(3) var<storage, read_write> areas: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3u,
        @builtin(num_workgroups) nwg: vec3u) {
    let i = workgroup_index(wid, nwg) * 64u + lid;
    if (i >= chunk.count) {
        return;
    }
    let t = chunk.start + i;
    let a = world_pos[faces[3u * t]].xyz;
    let b = world_pos[faces[3u * t + 1u]].xyz;
    let c = world_pos[faces[3u * t + 2u]].xyz;
    areas[t] = 0.5 * length(cross(b - a, c - a));
}
"""


def area_pass(wgsl: str = AREA_WGSL, **kw) -> wr.Pass:
    return wr.Pass("areas", wgsl, grid="triangles", buffers={"areas": wr.Buffer(np.float32, "triangles")}, **kw)


def config(**kw) -> FrameConfig:
    base = dict(width=40, height=24, vis64=True, num_vertices=600, num_triangles=300,
                outputs=frozenset({"out_color", "out_ids"}), chunk_triangles=128)
    return FrameConfig(**{**base, **kw})


def names(steps) -> list[str]:
    return [s.timing_name for s in steps if isinstance(s, Dispatch)]


def test_custom_passes_go_where_they_ask_in_the_plan():
    c = config()
    plan = build_plan(c)
    after_raster = insert_passes(plan, c, [area_pass(after="raster_tile")])
    n = names(after_raster)
    last_raster = len(n) - 1 - n[::-1].index("raster_tile")
    assert n[last_raster + 1: last_raster + 4] == ["areas"] * 3 and n[last_raster + 4] == "background"
    # one dispatch per chunk, each bound to its chunk's slot; its buffer cleared first
    areas = [s for s in after_raster if isinstance(s, Dispatch) and s.name == "areas"]
    assert [s.bound("chunk") for s in areas] == [Bind("chunk", k * CHUNK_STRIDE, 16) for k in range(3)]
    assert [s.grid for s in areas] == [(2, 1, 1), (2, 1, 1), (1, 1, 1)]           # 128, 128, 44 triangles
    assert after_raster[after_raster.index(areas[0]) - 1] == Clear("areas")
    before = names(insert_passes(plan, c, [area_pass(before="background")]))
    assert before.index("areas") == before.index("background") - 3
    last = names(insert_passes(plan, c, [area_pass()]))
    assert last[-3:] == ["areas"] * 3
    # an anchor the frame leaves out (transform: world-space vertices still valid) keeps its place
    skipped = config(transform=False)
    n = names(insert_passes(build_plan(skipped), skipped, [area_pass(after="transform")]))
    assert "transform" not in n and n[:4] == ["areas", "areas", "areas", "cull_clusters"]
    with pytest.raises(PlanError, match="no pass 'rasterize' to go after"):
        insert_passes(plan, c, [area_pass(after="rasterize")])
    # after a custom pass: after its last dispatch, or where it would be when it has none
    post = wr.Pass("post", INVERT_WGSL, after="areas")
    n = names(insert_passes(plan, c, [area_pass(before="background"), post]))
    assert n[n.index("background") - 4:n.index("background")] == ["areas"] * 3 + ["post"]
    empty = config(num_triangles=0, num_vertices=0)
    steps = insert_passes(build_plan(empty), empty, [area_pass(before="background"), post])
    assert names(steps) == ["post", "background", "shade", "shade", "shade", "shade"]
    assert steps[steps.index(Clear("areas")) + 1].timing_name == "post"


def test_a_binding_the_frame_does_not_know_is_refused_before_any_dispatch(renderer, monkeypatch):
    ran = []
    monkeypatch.setattr(renderer.executor, "execute", lambda *a, **k: ran.append(a))
    mystery = AREA_WGSL.replace("var<storage, read> faces", "var<storage, read> mystery")
    scene, camera = quad_scene()
    with passes(renderer, wr.Pass("areas", mystery, grid="triangles",
                                  buffers={"areas": wr.Buffer(np.float32, "triangles")})):
        with pytest.raises(PlanError, match=r"variable 'mystery' binds buffer 'mystery', which this frame "
                                            r"does not know; bind it .* to one of \[.*'faces'.*'rays'.*'vis'"):
            renderer.render(scene, camera)
    depth = AREA_WGSL.replace("var<storage, read_write> areas", "var<storage, read_write> out_depth")
    with passes(renderer, wr.Pass("areas", depth, grid="triangles")):
        with pytest.raises(PlanError, match="'out_depth'.*request the depth output"):
            renderer.render(scene, camera, outputs="color")
    uniform = AREA_WGSL.replace("var<storage, read> faces", "var<uniform> faces")
    with passes(renderer, wr.Pass("areas", uniform.replace("array<u32>", "vec4u"), grid="triangles",
                                  buffers={"areas": wr.Buffer(np.float32, "triangles")})):
        with pytest.raises(PlanError, match="'faces' is declared as var<uniform> but buffer 'faces' is a storage"):
            renderer.render(scene, camera)
    with pytest.raises(PlanError, match=r"binds \['nothing'\], which the shader does not declare"):
        insert_passes([], config(), [area_pass(binds={"nothing": "faces"})])
    assert ran == []


# -- custom buffers, triangles grid, typed reads -------------------------------------------

def test_a_triangle_pass_over_several_chunks_reads_back_numpy_areas(renderer):
    """One invocation per triangle, over chunks of 100: each triangle's world-space area in a
    buffer of the pass's own, read back typed, and timed with profile=True."""
    mesh = wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2))      # 320 triangles
    scene = wr.Scene()
    scene.add(mesh, transform=wr.scale(1.5, 2.0, 1.0))
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    camera = wr.Camera.look_at((0, 0, 6), width=32, height=32)
    chunk, renderer.chunk_triangles = renderer.chunk_triangles, 100
    try:
        with passes(renderer, area_pass()):
            frame = renderer.render(scene, camera, read=["areas"], profile=True)
            again = renderer.read_buffer("areas")
    finally:
        renderer.chunk_triangles = chunk
    p = mesh.positions[mesh.faces] * np.array([1.5, 2.0, 1.0])
    want = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    got = frame.buffers["areas"]
    assert got.dtype == np.float32 and got.shape == (320,)
    np.testing.assert_allclose(got, want, rtol=1e-5)
    np.testing.assert_array_equal(again, got)
    assert frame.timings["areas"] > 0
    assert "areas" not in renderer.pool          # released with its pass


def test_buffers_read_back_with_their_layout_dtypes(renderer):
    scene, camera = quad_scene()
    scene.nodes[0].material.color = (0.25, 0.5, 0.75)
    frame = renderer.render(scene, camera, read=["materials", "faces", "frame", "out_ids"])
    mat = frame.buffers["materials"]
    assert mat.dtype == BUFFERS["materials"].dtype and mat.dtype.names[0] == "lit"
    np.testing.assert_allclose(mat["lit"]["color"][0, :3], (0.25, 0.5, 0.75), rtol=1e-6)
    np.testing.assert_array_equal(frame.buffers["faces"], [[0, 1, 2], [0, 2, 3]])
    assert tuple(frame.buffers["frame"]["frame"]["size"][0]) == (64, 48)
    ids = frame.buffers["out_ids"]
    assert ids.shape == (48, 64, 2) and ids.dtype == np.int32
    np.testing.assert_array_equal(ids[..., 0], frame.triangle_id)
    np.testing.assert_array_equal(renderer.read_buffer("out_ids"), ids)
    assert renderer.read_buffer("faces", np.uint32)[:6].tolist() == [0, 1, 2, 0, 2, 3]
    with pytest.raises(KeyError, match="no buffer 'nope'"):
        renderer.render(scene, camera, read=["nope"])
    with pytest.raises(ValueError, match=r"\['shadow_maps'\] are not part of this frame"):
        renderer.render(scene, camera, read=["shadow_maps"])


# -- bad kernels ----------------------------------------------------------------------------

def test_a_compile_error_names_the_file_and_line_through_the_imports(renderer, tmp_path):
    (tmp_path / "helpers.wgsl").write_text("// helpers\nfn brighten(c: vec3f) -> vec3f {\n"
                                           "    return c * undefined_gain;\n}\n")
    (tmp_path / "post.wgsl").write_text(
        "#import types\n#import helpers\n@group(0) @binding(0) var<uniform> frame: Frame;\n"
        "@group(0) @binding(1) var<storage, read_write> out_color: array<u32>;\n"
        "@compute @workgroup_size(8, 8)\nfn main(@builtin(global_invocation_id) g: vec3u) {\n"
        "    out_color[0] = pack4x8unorm(vec4f(brighten(vec3f(1.0)), 1.0));\n}\n")
    scene, camera = quad_scene()
    with passes(renderer, wr.Pass("post", tmp_path / "post.wgsl")):
        with pytest.raises(ShaderCompileError) as info:
            renderer.render(scene, camera)
    err = info.value
    assert err.file == str(tmp_path / "helpers.wgsl") and err.line == 3
    text = str(err)
    assert text.startswith(f"{tmp_path / 'helpers.wgsl'}:3:") and "undefined_gain" in text
    marked = [row for row in text.splitlines() if row.startswith(">")]
    assert len(marked) == 1 and "return c * undefined_gain;" in marked[0] and "[helpers.wgsl:3]" in marked[0]
    assert "[post.wgsl:" in text and "struct Frame" not in marked[0]
    assert renderer.render(scene, camera).color is not None         # the renderer is still usable
    bad = tmp_path / "post_bad.wgsl"
    bad.write_text((tmp_path / "post.wgsl").read_text().replace("#import helpers", "#import nowhere"))
    with pytest.raises(ShaderError, match=r"post_bad.wgsl:2: #import nowhere: no module nowhere.wgsl in .* or "
                                          r"wgraster's wgsl/shared/"):
        insert_passes([], config(), [wr.Pass("post", bad)])


def test_bad_passes_and_buffers_are_refused_by_name():
    with pytest.raises(ValueError, match="'shade' is a built-in pass; to replace it use Renderer.replace_shader"):
        wr.Pass("shade", AREA_WGSL)
    with pytest.raises(ValueError, match="grid 'rows' is not one of"):
        wr.Pass("x", AREA_WGSL, grid="rows")
    with pytest.raises(ValueError, match="after= or before=, not both"):
        wr.Pass("x", AREA_WGSL, after="shade", before="shade")
    with pytest.raises(ValueError, match="buffer name 'vis' is one of wgraster's own"):
        wr.Pass("x", AREA_WGSL, buffers={"vis": wr.Buffer()})
    with pytest.raises(ValueError, match="Buffer count 'texels'"):
        wr.Buffer(np.float32, "texels")
    with pytest.raises(ShaderError, match="cannot read shader file .*missing.wgsl"):
        wr.Pass("x", "missing.wgsl")
    with pytest.raises(ShaderError, match="workgroup size 'N' is neither an integer nor a const"):
        insert_passes([], config(), [area_pass(wgsl=AREA_WGSL.replace("workgroup_size(64)", "workgroup_size(N)"))])


def test_the_kernels_doc_lists_every_buffer():
    doc = (ROOT / "docs" / "kernels.md").read_text()
    missing = [name for name in BUFFERS if f"`{name}`" not in doc]
    assert not missing, f"docs/kernels.md does not list {missing}"


INVERT_WGSL = """
#import types
@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read_write> out_color: array<u32>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if (gid.x >= frame.size.x || gid.y >= frame.size.y) {
        return;
    }
    let p = gid.y * frame.size.x + gid.x;
    out_color[p] = out_color[p] ^ 0x00ffffffu;      // inverts r, g, b
}
"""


def test_the_command_line_runs_and_times_passes_and_variants(tmp_path, capsys):
    from wgraster.cli import main
    (tmp_path / "invert.wgsl").write_text(INVERT_WGSL)
    plain, inverted = tmp_path / "plain.png", tmp_path / "inverted.png"
    common = ["render", "--size", "48x32", "--device", "cpu"]
    assert main([*common, "-o", str(plain)]) == 0
    assert main([*common, "-o", str(inverted), "--pass", f"{tmp_path / 'invert.wgsl'}:after=shade",
                 "--replace", f"raster_tile={SHADER_DIR / 'raster_tile.wgsl'}", "--profile"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^  shade .* ms\n  invert +\d+\.\d+ ms$", out, re.M), out
    import imageio.v3 as iio
    a, b = iio.imread(plain), iio.imread(inverted)
    np.testing.assert_array_equal(b[..., :3], 255 - a[..., :3])
    assert main([*common, "-o", str(plain), "--replace", "raster=x.wgsl"]) == 2
    assert "no built-in pass or shared module 'raster'" in capsys.readouterr().err
    assert main([*common, "-o", str(plain), "--pass", f"{tmp_path / 'invert.wgsl'}:grid=rows"]) == 2
    assert "grid 'rows' is not one of" in capsys.readouterr().err


def test_the_pass_order_of_kernels_is_the_plans():
    """kernels.PASS_ORDER (where a pass anchored to one a frame leaves out goes) is the order
    in which build_plan's passes first appear."""
    from wgraster.config import ShadowMap
    from wgraster.kernels import PASS_ORDER
    c = config(gouraud=True, generated=30, shadows=(ShadowMap(64, 0),), features=frozenset({"LOCAL_LIGHTS"}),
               samples=4, layered=frozenset({"mask", "blend"}))
    assert list(dict.fromkeys(names(build_plan(c)))) == list(PASS_ORDER)


TILE_COVER_WGSL = """
#import types
@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> vis: array<vec2u>;
@group(0) @binding(2) var<storage, read_write> covered: array<u32>;

const WG: u32 = 4u;

@compute @workgroup_size(WG, WG)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if (gid.x >= frame.tiles.x || gid.y >= frame.tiles.y) {
        return;
    }
    var n = 0u;
    for (var y = gid.y * TILE; y < min((gid.y + 1u) * TILE, frame.size.y); y++) {
        for (var x = gid.x * TILE; x < min((gid.x + 1u) * TILE, frame.size.x); x++) {
            n += select(0u, 1u, vis[y * frame.size.x + x].y != 0u);
        }
    }
    covered[gid.y * frame.tiles.x + gid.x] = n;
}
"""


def test_a_tile_pass_counts_each_tiles_covered_pixels(renderer):
    """grid="tiles" (a const workgroup size): one invocation per 16 x 16 tile, against NumPy's
    count of covered pixels per tile of the triangle_id output."""
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2)))
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    camera = wr.Camera.look_at((0, 0, 3.2), width=90, height=70)      # 6 x 5 tiles, partial at the edges
    cover = wr.Pass("tile_cover", TILE_COVER_WGSL, grid="tiles", buffers={"covered": wr.Buffer(np.uint32, "tiles")})
    with passes(renderer, cover):
        frame = renderer.render(scene, camera, outputs="triangle_id", read=["covered"])
    hit = np.pad(frame.triangle_id >= 0, ((0, 10), (0, 6)))
    want = hit.reshape(5, 16, 6, 16).sum(axis=(1, 3)).ravel()
    assert (want == 0).any() and (want == 256).any() and ((want > 0) & (want < 256)).any()
    np.testing.assert_array_equal(frame.buffers["covered"], want)


RADIUS_WGSL = """
#import types
#import dispatch
@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> world_pos: array<vec4f>;
@group(0) @binding(2) var<storage, read_write> radius: array<f32>;

@compute @workgroup_size(WG_LINEAR)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) nwg: vec3u) {
    let v = linear_index(gid, nwg);
    if (v < frame.num_vertices) {
        radius[v] = length(world_pos[v].xyz);
    }
}
"""


def test_a_vertex_pass_reads_the_world_space_vertices(renderer):
    """grid="vertices" with the shared WG_LINEAR and linear_index, against NumPy on the
    read-back world_pos buffer (typed: one float32[4] per vertex)."""
    scene = wr.Scene()
    scene.add(wr.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=1)),
              transform=wr.translate(0.5, 0, 0) @ wr.scale(2.0))
    scene.add(wr.DirectionalLight(direction=(0, 0, -1)))
    radius = wr.Pass("radius", RADIUS_WGSL, grid="vertices", buffers={"radius": wr.Buffer(np.float32, "vertices")})
    with passes(renderer, radius):
        frame = renderer.render(scene, wr.Camera.look_at((0, 0, 8), width=16, height=16), read=["radius", "world_pos"])
    world = frame.buffers["world_pos"]
    assert world.shape == (42, 4) and world.dtype == np.float32
    np.testing.assert_allclose(np.sort(np.linalg.norm(world[:, :3] - (0.5, 0, 0), axis=1)), 2.0, rtol=1e-5)
    np.testing.assert_allclose(frame.buffers["radius"], np.linalg.norm(world[:, :3], axis=1), rtol=1e-6)
