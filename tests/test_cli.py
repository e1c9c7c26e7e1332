"""The command line: demo render, mesh files in every supported format, info, clear errors."""

from __future__ import annotations

import json
import re

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
from conftest import load_benchmark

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
    assert (displaced[..., 3] == 255).sum() > 500
    assert (displaced != flat).any(-1).sum() > 200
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
    assert "mesh file not found" in capsys.readouterr().err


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
    row = next(line for line in out.splitlines() if line.startswith("| ico2 | 64x48 |"))
    assert float(row.split("|")[10]) < 0.01      # mask diff: both draw the same pixels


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
