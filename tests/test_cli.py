"""The command line: demo render, mesh files in every supported format, info, clear errors."""

from __future__ import annotations

import json

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh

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


def test_lights_and_camera_flags(tmp_path):
    out = tmp_path / "x.png"
    assert main(["render", "-o", str(out), "--size", "64x48", "--eye", "0,5,5", "--target", "0,0,0",
                 "--light", "dir:0,-1,0:0.5", "--light", "point:0,3,0:20", "--light", "ambient:0.1",
                 "--light", "spot:0,4,0:0,-1,0", "--shading", "gouraud", "--profile"]) == 0
    assert out.exists()


def test_shadows_flag_darkens_the_floor_behind_the_spheres(tmp_path):
    plain, shadowed = tmp_path / "a.png", tmp_path / "b.png"
    assert main(["render", "-o", str(plain), "--size", "160x96"]) == 0
    assert main(["render", "-o", str(shadowed), "--size", "160x96", "--shadows", "512", "--pcf", "1"]) == 0
    a = iio.imread(plain).astype(int)
    b = iio.imread(shadowed).astype(int)
    assert a.shape == b.shape and (b.sum(-1) < a.sum(-1) - 30).sum() > 100
    area = tmp_path / "c.png"
    assert main(["render", "-o", str(area), "--size", "96x64", "--shadows", "256",
                 "--light", "area:0,4,2:0,-1,0:1:4", "--light", "ambient:0.1"]) == 0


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
    assert main(["render", str(path), "-o", str(out), "--size", "64x64", "--displace", str(tex),
                 "--displace-scale", "0.2", "--tessellation", "8"]) == 0
    plain = tmp_path / "plain.obj"
    trimesh.creation.box().export(plain)
    assert main(["render", str(plain), "-o", str(out), "--texture", str(tex)]) == 2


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
    """The benchmark's own smoke run (both renderers agree on coverage); it asserts no time."""
    assert main(["bench", "--scenes", "ico2", "overdraw", "--sizes", "64x48", "--frames", "1",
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
