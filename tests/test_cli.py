"""The command line: demo render, mesh files in every supported format, info, clear errors."""

from __future__ import annotations

import importlib.metadata
import json
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
from conftest import load_benchmark

import wgraster as wr
from wgraster.cli import main


def test_demo_renders_without_arguments(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["render", "--size", "200x120"]) == 0
    img = iio.imread(tmp_path / "wgraster.png")
    assert img.shape == (120, 200, 4)
    # three spheres and a floor: many distinct colours, fully opaque background
    assert len(np.unique(img.reshape(-1, 4), axis=0)) > 500
    assert (img[..., 3] == 255).all()


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb"])
def test_mesh_formats(tmp_path, ext):
    path = tmp_path / f"box.{ext}"
    trimesh.creation.box(extents=(1, 2, 3)).export(path)
    out = tmp_path / "box.png"
    assert main(["render", str(path), "-o", str(out), "--size", "96x64", "--shading", "flat",
                 "--outputs", "color,depth,normal,ids"]) == 0
    img = iio.imread(out)
    assert img.shape == (64, 96, 4) and (img[..., 3] == 255).sum() > 500
    folder = tmp_path / "box_outputs"
    depth = np.load(folder / "depth.npy")
    ids = np.load(folder / "triangle_id.npy")
    assert np.array_equal(np.isfinite(depth), ids >= 0) and ids.max() < 12
    cam = json.loads((folder / "camera.json").read_text())
    assert cam["width"] == 96 and len(cam["K"]) == 3
    assert "conventions" in json.loads((folder / "meta.json").read_text())


def _render(tmp_path, name: str, *args: str) -> np.ndarray:
    """Run ``wgraster render -o NAME.png ARGS`` (exit code 0) and read the image back."""
    out = tmp_path / f"{name}.png"
    assert main(["render", "-o", str(out), *args]) == 0
    return iio.imread(out)


def _brighter(lit: np.ndarray, unlit: np.ndarray) -> np.ndarray:
    """Pixels where ``lit`` is brighter than ``unlit`` (and nowhere darker: a light only adds)."""
    a, b = lit[..., :3].astype(int), unlit[..., :3].astype(int)
    assert (a >= b - 1).all(), f"{(a < b - 1).any(-1).sum()} pixels got darker"
    return (a - b).sum(-1) > 12


LIGHTS = ("--light", "dir:0,-1,0:0.5", "--light", "point:0,3,0:20", "--light", "ambient:0.1")
SPOT = ("--light", "spot:0,4,0:0,-1,0")


def test_lights_and_camera_flags(tmp_path, capsys):
    camera = ("--size", "64x48", "--eye", "0,5,5", "--target", "0,0,0", "--shading", "gouraud", "--profile")
    lit = _render(tmp_path, "lit", *camera, *LIGHTS, *SPOT)
    out = capsys.readouterr().out
    default = _render(tmp_path, "default", *camera)          # the demo's own lights
    no_spot = _render(tmp_path, "no_spot", *camera, *LIGHTS)
    assert lit.shape == default.shape == no_spot.shape == (48, 64, 4) and lit.dtype == np.uint8
    assert (lit != default).any(-1).sum() > 300, "--light flags did not replace the default lights"
    # the spot light adds where it shines: its 30-degree cone straight down on the middle
    # sphere and the floor around it, centred in the image; not the far floor, nor the sides
    spot = _brighter(lit, no_spot)
    assert spot.sum() > 300 and abs(np.nonzero(spot)[1].mean() - 31.5) < 3
    assert not spot[:12].any() and not spot[:, :6].any() and not spot[:, -6:].any()
    # --profile prints the warm frame's time per pass, the passes of this frame among them
    times = dict(re.findall(r"^  (\S.*?) +(\d+\.\d\d) ms$", out, re.M))
    passes = {"transform", "light_vertices", "cull_clusters", "setup", "clip", "bin_count", "bin_scan",
              "bin_scatter", "raster_tile", "background", "shade", "total"}
    assert passes <= set(times), f"missing per-pass lines: {sorted(passes - set(times))}\n{out}"
    assert all(float(ms) >= 0 for ms in times.values())
    assert float(times["total"]) >= max(float(times[p]) for p in passes - {"total"})


def test_shadows_flag_darkens_the_floor_behind_the_spheres(tmp_path):
    a = _render(tmp_path, "a", "--size", "160x96").astype(int)
    b = _render(tmp_path, "b", "--size", "160x96", "--shadows", "512", "--pcf", "1").astype(int)
    assert a.shape == b.shape and (b.sum(-1) < a.sum(-1) - 30).sum() > 100


def test_area_light_flag(tmp_path):
    shadows = ("--size", "96x64", "--shadows", "256", "--light", "ambient:0.1")
    area = _render(tmp_path, "area", *shadows, "--light", "area:0,4,2:0,-1,0:1:4")
    ambient = _render(tmp_path, "ambient", *shadows)
    assert area.shape == ambient.shape == (64, 96, 4) and area.dtype == np.uint8
    assert _brighter(area, ambient).sum() > 500        # the area light lights the floor and spheres


@pytest.mark.slow
def test_texture_flags(tmp_path):
    mesh = trimesh.creation.box()
    uv = np.c_[mesh.vertices[:, 0] + 0.5, mesh.vertices[:, 1] + 0.5]
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv)
    path = tmp_path / "box.obj"
    mesh.export(path)
    tex = tmp_path / "checker.png"
    iio.imwrite(tex, (((np.indices((64, 64)) // 8).sum(0) % 2) * 255).astype(np.uint8))
    out = tmp_path / "t.png"
    assert main(["render", str(path), "-o", str(out), "--size", "64x64", "--texture", str(tex),
                 "--bump", str(tex), "--relief", str(tex)]) == 0
    assert len(np.unique(iio.imread(out).reshape(-1, 4), axis=0)) > 10
    displaced = _render(tmp_path, "displaced", str(path), "--size", "64x64", "--displace", str(tex),
                        "--displace-scale", "0.2", "--tessellation", "8")
    flat = _render(tmp_path, "flat", str(path), "--size", "64x64")   # the same box, no displacement
    assert displaced.shape == flat.shape == (64, 64, 4) and displaced.dtype == np.uint8
    assert (displaced[..., 3] == 255).all() and (displaced != flat).any(-1).sum() > 200
    transparent = ("--background", "0,0,0,0")
    displaced = _render(tmp_path, "displaced", *transparent, str(path), "--size", "64x64", "--displace", str(tex),
                        "--displace-scale", "0.2", "--tessellation", "8")
    flat = _render(tmp_path, "flat", *transparent, str(path), "--size", "64x64")
    assert ((displaced[..., 3] > 0) != (flat[..., 3] > 0)).sum() > 50   # the outline moved: geometry
    plain = tmp_path / "plain.obj"
    trimesh.creation.box().export(plain)
    assert main(["render", str(plain), "-o", str(out), "--texture", str(tex)]) == 2


# Lands with the CLI change that refuses flags which would have no effect (fails until then).
@pytest.mark.parametrize("mesh, args", [
    (False, ["--color", "1,0,0"]), (False, ["--texture", "TEX"]), (False, ["--bump", "TEX"]),
    (False, ["--bump-strength", "0.1"]), (False, ["--normal-map", "TEX"]), (False, ["--relief", "TEX"]),
    (False, ["--relief-scale", "0.1"]), (False, ["--displace", "TEX"]), (False, ["--displace-scale", "0.1"]),
    (False, ["--pcf", "1"]), (True, ["--pcf", "1"]), (False, ["--up", "0,0,1"]), (False, ["--fov", "30"]),
])
def test_ignored_flags_are_errors(tmp_path, capsys, mesh, args):
    """Material flags without a mesh file, --pcf without --shadows, and --up / --fov without
    --eye / --target (demo scene) would be silently ignored: exit code 2, one line naming the
    flag, nothing written. The files named exist, so only the flag combination is wrong."""
    tex = tmp_path / "height.png"
    iio.imwrite(tex, np.full((8, 8), 128, np.uint8))
    box = tmp_path / "box.obj"
    trimesh.creation.box().export(box)
    out = tmp_path / "o.png"
    argv = ["render", *([str(box)] if mesh else []), "-o", str(out), "--size", "32x24",
            *(str(tex) if a == "TEX" else a for a in args)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wgraster:") and "\n" not in err and args[0] in err, err
    assert not out.exists()


def test_info(capsys):
    assert main(["info"]) == 0
    text = capsys.readouterr().out
    assert "visibility path" in text and "Vulkan" in text


def test_missing_file_message(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.obj"), "-o", str(tmp_path / "o.png")]) == 2
    assert f"file not found: {tmp_path / 'nope.obj'}" in capsys.readouterr().err


def test_unreadable_file_message(tmp_path, capsys):
    bad = tmp_path / "bad.ply"
    bad.write_text("this is not a mesh")
    assert main(["render", str(bad), "-o", str(tmp_path / "o.png")]) == 2
    assert "error" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--size", "0x10"], "image size"),
    (["--size", "big"], "size must look like"),
    (["--light", "laser:1"], "bad light"),
    (["--light", "area:0,1,0:0,-1,0:-2"], "bad light"),
    (["--shadows", "100"], "shadow resolution"),
    (["--outputs", "color,albedo"], "unknown output"),
])
def test_bad_arguments(tmp_path, capsys, args, message):
    code = None
    try:
        code = main(["render", "-o", str(tmp_path / "o.png"), *args])
    except SystemExit as exc:  # argparse errors exit 2
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_bench_runs(capsys):
    """The benchmark's own smoke run, benchmarks/bench.py (both renderers agree on coverage);
    it asserts no time."""
    bench = load_benchmark("bench")
    assert bench.main(["--scenes", "ico2", "overdraw", "--sizes", "64x48", "--frames", "1",
                       "--warmup", "0", "--shadows"]) == 0
    out = capsys.readouterr().out
    assert "| ico2 | 64x48 |" in out and "Cost of shadows" in out
    # every material double-sided: a row for ico2, none for overdraw (double-sided already)
    assert "| ico2-ds | 64x48 |" in out and "overdraw-ds" not in out
    row = next(line for line in out.splitlines() if line.startswith("| ico2 | 64x48 |"))
    assert float(row.split("|")[10]) < 0.01      # mask diff: both draw the same pixels
    assert float(row.split("|")[12]) < 1.0       # id diff %: both show the same triangles


def test_no_matching_adapter_is_one_clear_message(monkeypatch, capsys):
    monkeypatch.setenv("WGRASTER_DEVICE", "no-such-gpu")
    assert main(["info"]) == 3
    err = capsys.readouterr().err
    assert "no Vulkan adapter matches 'no-such-gpu'" in err and "mesa-vulkan-drivers" in err


def test_no_adapter_at_all_says_what_to_install(monkeypatch, capsys):
    import wgpu

    monkeypatch.setattr(wgpu.gpu, "enumerate_adapters_sync", lambda: [])
    assert main(["render", "-o", "never.png"]) == 3
    err = capsys.readouterr().err
    assert "sudo apt-get install -y mesa-vulkan-drivers" in err


# -- issue 21: bad input exits 2 with one line naming the flag; loss-free, up-aware defaults --

def _main(argv: list[str]) -> int:
    """main's exit code, also when argparse exits (--help, --version)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("wgraster:") and "\n" not in err and "Traceback" not in err, err
    return err


@pytest.fixture
def no_render(monkeypatch):
    """Fail the test if anything is rendered."""
    import wgraster.renderer

    def refuse(*args, **kwargs):
        raise AssertionError("rendered although the command line was bad")

    monkeypatch.setattr(wgraster.renderer, "Renderer", refuse)


@pytest.mark.parametrize("output, message", [
    ("outnoext", "no file extension"), ("x.exr", "cannot write images of type '.exr'"),
    ("folder", "is a directory"), ("missing/x.png", "does not exist"),
])
def test_output_path_is_checked_before_rendering(tmp_path, capsys, no_render, output, message):
    (tmp_path / "folder").mkdir()
    assert _main(["render", "-o", str(tmp_path / output), "--size", "32x24"]) == 2
    err = _one_line_error(capsys)
    assert "-o/--output" in err and message in err, err
    assert sorted(os.listdir(tmp_path)) == ["folder"]


def test_outputs_folder_taken_by_a_file_is_refused_before_rendering(tmp_path, capsys, no_render):
    (tmp_path / "o_outputs").write_text("not a folder")
    assert _main(["render", "-o", str(tmp_path / "o.png"), "--outputs", "depth"]) == 2
    assert "o_outputs, which is a file" in _one_line_error(capsys)


def test_jpeg_output_is_rgb(tmp_path):
    img = _render_to(tmp_path / "demo.jpg", "--size", "64x40")
    assert img.shape == (40, 64, 3) and img.dtype == np.uint8 and img.mean() > 10


def _render_to(path, *args: str) -> np.ndarray:
    assert main(["render", "-o", str(path), *args]) == 0
    return iio.imread(path)


@pytest.fixture
def box_files(tmp_path):
    """A box OBJ with uvs, a valid PNG and a corrupt one."""
    mesh = trimesh.creation.box()
    mesh.visual = trimesh.visual.TextureVisuals(uv=mesh.vertices[:, :2] + 0.5)
    mesh.export(tmp_path / "box.obj")
    iio.imwrite(tmp_path / "ok.png", np.full((8, 8), 128, np.uint8))
    (tmp_path / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00\x00\x00\x0dIHDR" + b"garbage" * 20)
    return tmp_path


@pytest.mark.parametrize("flag", ["--texture", "--bump", "--normal-map", "--relief", "--displace"])
def test_corrupt_image_names_the_flag(box_files, capsys, flag):
    """A corrupt PNG used to end in a SyntaxError traceback from Pillow."""
    out = box_files / "o.png"
    assert _main(["render", str(box_files / "box.obj"), "-o", str(out), "--size", "32x24",
                  flag, str(box_files / "corrupt.png")]) == 2
    err = _one_line_error(capsys)
    assert f"{flag} {box_files / 'corrupt.png'}:" in err, err
    assert not out.exists()


# (flag values, the flag the message must name); every one is refused before rendering
BAD_FLAGS = [
    (["--fov", "0"], "--fov"), (["--fov", "nan"], "--fov"), (["--fov", "200"], "--fov"), (["--fov", "x"], "--fov"),
    (["--size", "0x10"], "--size"), (["--size", "x"], "--size"), (["--size=-4x3"], "--size"),
    (["--eye", "nan,0,0"], "--eye"), (["--eye", "1,2"], "--eye"), (["--eye", "0,1e39,0"], "--eye"),
    (["--target", "0,inf,0"], "--target"), (["--eye", "1,1,1", "--target", "1,1,1"], "--eye, --target"),
    (["--up", "0,0,0"], "--up"), (["--up", "1,1"], "--up"), (["--eye", "0,5,0", "--up", "0,1,0"], "--eye, --up"),
    (["--shadows", "17"], "--shadows"), (["--shadows", "x"], "--shadows"),
    (["--shadows", "--pcf", "0"], "--pcf"), (["--shadows", "--pcf", "99"], "--pcf"),
    (["--shading", "toon"], "--shading"), (["--color", "nan,0,0"], "--color"), (["--color", "1"], "--color"),
    (["--bump", "OK", "--bump-strength", "nan"], "--bump-strength"),
    (["--relief", "OK", "--relief-scale=-1"], "--relief-scale"),
    (["--displace", "OK", "--displace-scale", "nan"], "--displace-scale"),
    (["--displace", "OK", "--tessellation", "0"], "--tessellation"),
    (["--displace", "OK", "--tessellation", "1.5"], "--tessellation"),
    (["--texture", "missing.png"], "--texture"), (["--texture", "box.obj"], "--texture"),
    (["--outputs", "albedo"], "--outputs"), (["--outputs", "color,,depth"], "--outputs"),
    (["--background", "2,0,0,1"], "--background"), (["--background", "0,0,0"], "--background"),
    (["--light", "dir:0,0,0"], "--light"), (["--light", "ambient:nan"], "--light"), (["--light", "laser"], "--light"),
    (["--samples", "3"], "--samples"), (["--samples", "x"], "--samples"),
    (["--nonsense"], "--nonsense"),
]


@pytest.mark.parametrize("args, flag", BAD_FLAGS, ids=[" ".join(a) for a, _ in BAD_FLAGS])
def test_bad_flag_values_name_the_flag(box_files, capsys, no_render, args, flag):
    argv = ["render", str(box_files / "box.obj"), "-o", str(box_files / "o.png"), "--size", "32x24",
            *(str(box_files / "ok.png") if a == "OK" else str(box_files / a) if a.endswith((".png", ".obj"))
              else a for a in args)]
    assert _main(argv) == 2
    err = _one_line_error(capsys)
    assert flag in err, err
    assert "eye must be three finite numbers" not in err      # what --fov 0 used to say
    assert not (box_files / "o.png").exists()


PYPROJECT = (Path(__file__).parents[1] / "pyproject.toml").read_text()   # no tomllib in Python 3.10


def test_version(capsys):
    assert _main(["--version"]) == 0
    assert capsys.readouterr().out == f"wgraster {wr.__version__}\n"
    assert re.search(r'^version = "(.*)"$', PYPROJECT, re.M)[1] == wr.__version__
    assert importlib.metadata.version("wgraster") == wr.__version__


def test_outputs_take_the_python_names_too(tmp_path):
    def files(outputs: str) -> list[str]:
        out = tmp_path / f"{outputs.replace(',', '-')}.png"
        assert main(["render", "-o", str(out), "--size", "32x24", "--outputs", outputs]) == 0
        return sorted(os.listdir(tmp_path / f"{out.stem}_outputs"))

    meta = ["camera.json", "color.png", "meta.json"]
    assert files("triangle_id") == sorted([*meta, "triangle_id.npy"])
    assert files("instance_id,color_linear") == sorted([*meta, "instance_id.npy", "color_linear.npy"])
    assert files("ids,linear") == sorted([*meta, "triangle_id.npy", "instance_id.npy", "color_linear.npy"])


def test_samples_anti_alias_the_render_and_coverage_is_saved(tmp_path):
    box = tmp_path / "box.obj"
    trimesh.creation.box().export(box)
    args = ("--size", "64x48", "--background", "0,0,0,0", "--outputs", "coverage")
    hard = _render(tmp_path, "hard", str(box), *args)
    soft = _render(tmp_path, "soft", str(box), *args, "--samples", "4")
    assert set(np.unique(hard[..., 3])) == {0, 255}
    assert {64, 128, 191} <= set(np.unique(soft[..., 3]))        # partly covered edge pixels
    coverage = np.load(tmp_path / "soft_outputs" / "coverage.npy")
    np.testing.assert_array_equal(soft[..., 3], np.round(255 * coverage))


def test_mesh_render_is_opaque_by_default(tmp_path):
    box = tmp_path / "box.obj"
    trimesh.creation.box().export(box)
    img = _render(tmp_path, "opaque", str(box), "--size", "64x48")
    assert (img[..., 3] == 255).all()
    assert (img[0, 0, :3] == (13, 15, 23)).all()     # the demo's background, sRGB (0.05, 0.06, 0.09)
    clear = _render(tmp_path, "clear", str(box), "--size", "64x48", "--background", "0,0,0,0")
    assert clear[0, 0, 3] == 0 and (clear[..., 3] == 255).sum() > 300


def _asymmetric_mesh() -> trimesh.Trimesh:
    """A box with a cone on top and a bump on one side: every view of it differs."""
    parts = [trimesh.creation.box(extents=(1.0, 0.6, 0.8)),
             trimesh.creation.cone(radius=0.3, height=0.7, sections=16),
             trimesh.creation.icosphere(subdivisions=1, radius=0.2)]
    parts[1].apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))  # tip up (+y)
    parts[1].apply_translation((0.2, 0.3, 0.0))
    parts[2].apply_translation((0.5, -0.1, 0.3))
    return trimesh.util.concatenate(parts)


def test_z_up_mesh_with_up_flag_looks_like_the_y_up_mesh(tmp_path):
    """A z-up scan rendered with --up 0,0,1 is framed and lit along its up axis: the same
    image as the y-up mesh with the default up (it used to be seen from straight above and
    lit from behind)."""
    y_up = _asymmetric_mesh()
    v = y_up.vertices
    z_up = trimesh.Trimesh(np.c_[v[:, 0], -v[:, 2], v[:, 1]], y_up.faces, process=False)   # y -> z, z -> -y
    y_up.export(tmp_path / "y.obj")
    z_up.export(tmp_path / "z.obj")
    args = ("--size", "96x72", "--outputs", "ids")
    a = _render(tmp_path, "y", str(tmp_path / "y.obj"), *args).astype(int)
    b = _render(tmp_path, "z", str(tmp_path / "z.obj"), "--up", "0,0,1", *args).astype(int)
    ids_a, ids_b = (np.load(tmp_path / f"{n}_outputs" / "triangle_id.npy") for n in "yz")
    assert (ids_a >= 0).sum() > 800 and len(np.unique(ids_a)) > 40
    assert np.array_equal(ids_a, ids_b)
    assert np.abs(a - b).max() <= 1
    lit = a[ids_a >= 0][:, :3].sum(-1)
    assert np.percentile(lit, 75) > 200     # the key light reaches the faces the camera sees


def _latin1_obj(path) -> None:
    text = trimesh.exchange.obj.export_obj(trimesh.creation.box())
    path.write_bytes(("o caf\u00e9\n" + text).encode("latin-1"))


def test_obj_with_a_latin1_name_loads(tmp_path, capsys):
    """trimesh decodes non-UTF-8 files with charset-normalizer: a dependency of wgraster."""
    path = tmp_path / "cafe.obj"
    _latin1_obj(path)
    assert wr.Mesh.load(path).num_triangles == 12
    assert main(["render", str(path), "-o", str(tmp_path / "cafe.png"), "--size", "32x24"]) == 0
    dependencies = PYPROJECT.split("dependencies = [", 1)[1].split("]", 1)[0]
    assert '"charset-normalizer' in dependencies


def test_no_xdg_runtime_dir_errors_from_mesa(tmp_path):
    """Mesa printed 'error: XDG_RUNTIME_DIR is invalid or not set' once per driver when the
    variable is unset (CI, containers): wgraster gives the process a private one, removed at
    exit."""
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    env["PYTHONPATH"] = str(Path(wr.__file__).parents[1])    # this wgraster, wherever it is
    done = subprocess.run([sys.executable, "-m", "wgraster", "info"], env=env, capture_output=True, text=True,
                          cwd=tmp_path)
    assert done.returncode == 0 and "visibility path" in done.stdout, done.stderr
    assert "XDG_RUNTIME_DIR" not in done.stderr, done.stderr
    script = "import os, wgraster; wgraster.Renderer().close(); print(os.environ['XDG_RUNTIME_DIR'])"
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, cwd=tmp_path)
    private = done.stdout.strip()
    assert done.returncode == 0 and private and "XDG_RUNTIME_DIR" not in done.stderr, done.stderr
    assert not os.path.exists(private)      # removed at exit


def test_a_valid_runtime_dir_is_kept(tmp_path, monkeypatch):
    from wgraster.device import ensure_runtime_dir

    mine = tmp_path / "run"
    mine.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(mine))
    ensure_runtime_dir()
    assert os.environ["XDG_RUNTIME_DIR"] == str(mine)
    mine.chmod(0o755)   # readable by others: not a valid runtime dir
    ensure_runtime_dir()
    private = os.environ["XDG_RUNTIME_DIR"]
    assert private != str(mine) and stat.S_IMODE(os.stat(private).st_mode) == 0o700


def test_a_gltf_scene_renders_with_its_own_camera_and_lights(tmp_path, capsys):
    """``wgraster render scene.gltf`` goes through Scene.load: the file's first camera and its
    lights, the file's warnings printed as the CLI's."""
    from test_assets import quad_gltf

    from wgraster.demo import BACKGROUND

    path = tmp_path / "scene.gltf"
    quad_gltf(path, nodes=[{"name": "quad", "mesh": 0},
                           {"name": "eye", "camera": 0, "translation": [0.3, 0.2, 4]},
                           {"name": "sun", "extensions": {"KHR_lights_punctual": {"light": 0}}}],
              materials=[{"name": "teal", "pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.6, 0.5, 1],
                                                                   "metallicFactor": 0}}],
              cameras=[{"type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.1, "zfar": 20}}],
              extensionsUsed=["KHR_lights_punctual", "EXT_made_up"],
              extensions={"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 2}]}})
    img = _render(tmp_path, "cli", str(path), "--size", "48x32")
    assert "wgraster: warning:" in capsys.readouterr().err
    with pytest.warns(wr.AssetWarning, match="EXT_made_up"):
        scene = wr.Scene.load(path)
    scene.background = BACKGROUND
    assert len(scene.lights) == 1
    with wr.Renderer() as r:
        expected = r.render(scene, scene.cameras[0].camera(48, 32)).color
    np.testing.assert_array_equal(img, expected)
    assert (img[16, 24, :3] != img[0, 0, :3]).any()      # the quad fills the middle
