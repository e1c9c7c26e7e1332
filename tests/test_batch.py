"""Many views: Renderer.render_views, render_many over this process, a spawn process pool, Dask
and Ray (byte-identical files), resume after a failed job or a killed run, the fork guard, bad
input, and the PNG writer that keeps saving cheap."""

from __future__ import annotations

import filecmp
import io
import json
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import time

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
from PIL import Image

import wgraster as wr
from wgraster import batch
from wgraster.cli import main
from wgraster.frame import png_bytes

SIZE = 64


@pytest.fixture(scope="module")
def mesh_path(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("scene") / "ico.ply"
    tm = trimesh.creation.icosphere(3)
    tm.vertices[:, 0] *= 1.5          # not symmetric, so that the views differ
    tm.export(path)
    return str(path)


def _jobs(mesh_path: str, n: int = 3) -> list[wr.Job]:
    return [wr.Job(f"view_{i}", mesh_path, {"azimuth": 50.0 * i, "elevation": 15, "width": SIZE, "height": SIZE})
            for i in range(n)]


def _view_files(out_dir) -> dict[str, list[str]]:
    """id -> the files of each view folder (the manifest and hidden folders left out)."""
    return {d: sorted(os.listdir(os.path.join(out_dir, d))) for d in sorted(os.listdir(out_dir))
            if os.path.isdir(os.path.join(out_dir, d)) and not d.startswith(".")}


def _assert_same_views(a, b, ids=None) -> None:
    """The view folders of two output directories hold the same files, byte for byte."""
    fa, fb = _view_files(a), _view_files(b)
    ids = sorted(fa) if ids is None else ids
    assert {i: fa[i] for i in ids} == {i: fb.get(i) for i in ids}
    for i in ids:
        match, mismatch, errors = filecmp.cmpfiles(os.path.join(a, i), os.path.join(b, i), fa[i], shallow=False)
        assert not mismatch and not errors, (i, mismatch, errors)


@pytest.fixture(scope="module")
def reference(mesh_path, tmp_path_factory) -> str:
    """The views of ``_jobs`` rendered in this process, without any interruption."""
    out = tmp_path_factory.mktemp("reference")
    result = wr.render_many(_jobs(mesh_path), out, workers=0, progress=False)
    assert result.done == ["view_0", "view_1", "view_2"] and not result.failed and not result.skipped
    return str(out)


# -- render_views ---------------------------------------------------------------------------------
def test_render_views_gives_the_frames_of_render(renderer, mesh_path):
    scene = wr.Scene.load(mesh_path)
    scene.add(wr.DirectionalLight(direction=(0, -1, -1)))
    cams = wr.Camera.orbit(scene, 3, width=SIZE, height=SIZE)
    frames = list(renderer.render_views(scene, cams, outputs=("color", "depth", "triangle_id")))
    assert len(frames) == 3
    for frame, cam in zip(frames, cams, strict=True):
        one = renderer.render(scene, cam, outputs=("color", "depth", "triangle_id"))
        for name in ("color", "depth", "triangle_id"):
            assert np.array_equal(getattr(frame, name), getattr(one, name)), name
    assert not np.array_equal(frames[0].color, frames[1].color)
    with pytest.raises(TypeError, match=r"cameras\[1\] is a dict"):
        next(renderer.render_views(scene, [cams[0], {"eye": (0, 0, 1)}]))


# -- the same bytes from every engine -----------------------------------------------------------
def test_the_views_are_complete_and_listed(reference):
    views = _view_files(reference)
    want = ["camera.json", "color.png", "depth.npy", "instance_id.npy", "job.json", "meta.json", "normal.npy",
            "triangle_id.npy"]
    assert views == {f"view_{i}": want for i in range(3)}
    records = [json.loads(line) for line in open(os.path.join(reference, "manifest.jsonl"))]
    assert [r["id"] for r in records] == ["view_0", "view_1", "view_2"]
    for r in records:
        marker = json.load(open(os.path.join(reference, r["id"], "job.json")))
        assert r["status"] == "done" and r["hash"] == marker["hash"] and r["files"] == want
        assert r["render_ms"] > 0 and r["save_ms"] > 0
    color = iio.imread(os.path.join(reference, "view_1", "color.png"))
    ids = np.load(os.path.join(reference, "view_1", "triangle_id.npy"))
    assert color.shape == (SIZE, SIZE, 4) and (ids >= 0).sum() > SIZE * SIZE / 8
    assert not os.path.exists(os.path.join(reference, ".partial"))


def test_a_second_run_skips_finished_jobs(mesh_path, reference, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(reference, out)
    before = {f: os.stat(os.path.join(out, "view_0", f)).st_mtime_ns for f in os.listdir(out / "view_0")}
    result = wr.render_many(_jobs(mesh_path), out, workers=0, progress=False)
    assert result.skipped == ["view_0", "view_1", "view_2"] and not result.done
    assert before == {f: os.stat(os.path.join(out, "view_0", f)).st_mtime_ns for f in os.listdir(out / "view_0")}
    # another job under the same id (other outputs) is rendered again and replaces the folder
    jobs = _jobs(mesh_path)
    jobs[2].outputs = ("color", "depth")
    result = wr.render_many(jobs, out, workers=0, progress=False)
    assert result.done == ["view_2"] and result.skipped == ["view_0", "view_1"]
    assert _view_files(out)["view_2"] == ["camera.json", "color.png", "depth.npy", "job.json", "meta.json"]
    # previews are part of the job: asking for them renders the views again, with the two images
    result = wr.render_many(_jobs(mesh_path)[:1], out, workers=0, progress=False, previews=True)
    assert result.done == ["view_0"]
    assert {"depth_mm.png", "normal.png"} <= set(_view_files(out)["view_0"])
    # resume=False renders everything again, to the same bytes
    result = wr.render_many(_jobs(mesh_path), out, workers=0, progress=False, resume=False)
    assert result.done == ["view_0", "view_1", "view_2"]
    _assert_same_views(reference, out)
    assert len(open(out / "manifest.jsonl").readlines()) == 3


def test_scene_objects_render_like_their_file(mesh_path, reference, tmp_path):
    """A Scene object in a job gives the bytes of the same scene read from its file (with
    the default lights a file without lights gets), and its digest ignores version counters."""
    scenes = []
    for _ in range(2):
        scene = wr.Scene.load(mesh_path)
        scenes.append(scene)
    assert batch.scene_digest(scenes[0]) == batch.scene_digest(scenes[1])
    scenes[1].nodes[0].material.color = (0.5, 0.5, 0.5)
    assert batch.scene_digest(scenes[0]) != batch.scene_digest(scenes[1])
    scene = scenes[0]
    jobs = []
    for job in _jobs(mesh_path):
        camera = batch.resolve_camera(job.camera, scene)
        lit = wr.Scene.load(mesh_path)
        lit.lights[:] = batch.camera_lights(camera)
        jobs.append(wr.Job(job.id, lit, camera))
    wr.render_many(jobs, tmp_path, workers=0, progress=False)
    for i in range(3):
        for name in ("color.png", "depth.npy", "normal.npy", "triangle_id.npy"):
            assert filecmp.cmp(os.path.join(reference, f"view_{i}", name), tmp_path / f"view_{i}" / name,
                               shallow=False), name


@pytest.mark.slow
def test_a_process_pool_writes_the_same_bytes(mesh_path, reference, tmp_path):
    result = wr.render_many(_jobs(mesh_path), tmp_path, workers=2, progress=False)
    assert sorted(result.done) == ["view_0", "view_1", "view_2"] and not result.failed
    _assert_same_views(reference, tmp_path)


@pytest.mark.slow
def test_dask_writes_the_same_bytes(mesh_path, reference, tmp_path):
    distributed = pytest.importorskip("distributed") if not os.environ.get("CI") else __import__("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        result = wr.render_many(_jobs(mesh_path), tmp_path, executor=client.get_executor(), progress=False)
    assert sorted(result.done) == ["view_0", "view_1", "view_2"] and not result.failed
    _assert_same_views(reference, tmp_path)


@pytest.mark.slow
def test_ray_writes_the_same_bytes(mesh_path, reference, tmp_path):
    ray = pytest.importorskip("ray") if not os.environ.get("CI") else __import__("ray")
    from wgraster.ray_adapter import RayExecutor

    ray.init(num_cpus=2, include_dashboard=False)
    try:
        executor = RayExecutor()
        assert executor.num_actors == 2
        result = wr.render_many(_jobs(mesh_path), tmp_path, executor=executor, progress=False)
        executor.shutdown()
    finally:
        ray.shutdown()
    assert sorted(result.done) == ["view_0", "view_1", "view_2"] and not result.failed
    _assert_same_views(reference, tmp_path)


# -- failures and resume ----------------------------------------------------------------------------
def test_a_failing_job_is_recorded_and_redone(mesh_path, reference, tmp_path):
    jobs = _jobs(mesh_path)
    jobs[1] = wr.Job("view_1", mesh_path, {"eye": [0, 0, 0], "target": [0, 0, 0], "width": SIZE, "height": SIZE})
    missing = wr.Job("lost", str(tmp_path / "nowhere.ply"), {"azimuth": 0, "elevation": 0})
    result = wr.render_many(jobs + [missing], tmp_path / "out", workers=0, progress=False)
    assert result.done == ["view_0", "view_2"]
    assert result.failed["view_1"] == "ValueError: eye and target coincide"
    assert result.failed["lost"] == f"FileNotFoundError: scene file not found: {tmp_path / 'nowhere.ply'}"
    assert sorted(_view_files(tmp_path / "out")) == ["view_0", "view_2"]
    records = {json.loads(line)["id"]: json.loads(line) for line in open(tmp_path / "out" / "manifest.jsonl")}
    assert records["view_1"]["status"] == "failed" and "coincide" in records["view_1"]["error"]
    result = wr.render_many(_jobs(mesh_path), tmp_path / "out", workers=0, progress=False)
    assert result.done == ["view_1"] and result.skipped == ["view_0", "view_2"]
    _assert_same_views(reference, tmp_path / "out")
    records = {json.loads(line)["id"]: json.loads(line) for line in open(tmp_path / "out" / "manifest.jsonl")}
    assert records["view_1"]["status"] == "done" and records["lost"]["status"] == "failed"


class _ExitWhenLoaded:
    """Pickled as a scene: loading it ends the worker process at once (as a crash would)."""

    def __reduce__(self):
        return os._exit, (7,)


@pytest.mark.slow
def test_a_dying_worker_fails_its_job_only(mesh_path, reference, tmp_path):
    killer = tmp_path / "killer.pickle"
    killer.write_bytes(pickle.dumps(_ExitWhenLoaded()))
    jobs = _jobs(mesh_path) + [wr.Job("killer", str(killer), {"azimuth": 0, "elevation": 0})]
    result = wr.render_many(jobs, tmp_path / "out", workers=2, progress=False)
    assert sorted(result.done) == ["view_0", "view_1", "view_2"]
    assert result.failed == {"killer": "the worker process died while rendering it (also when rendered alone)"}
    _assert_same_views(reference, tmp_path / "out")


DRIVER = textwrap.dedent("""
    import sys, wgraster as wr
    jobs = [wr.Job(f"view_{i}", sys.argv[1], {"azimuth": 50.0 * i, "elevation": 15, "width": 64, "height": 64})
            for i in range(3)]
    jobs.insert(1, wr.Job("slow", sys.argv[1], {"azimuth": 5, "elevation": 5, "width": 2048, "height": 2048}))
    wr.render_many(jobs, sys.argv[2], workers=0, progress=True)
""")


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_same_bytes(mesh_path, reference, tmp_path):
    """SIGKILL the driver part-way (after its first view): what it left is whole, and a re-run
    completes every view with the bytes of an uninterrupted run."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, mesh_path, str(out)], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "view_0" / "job.json").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (out / "view_0" / "job.json").exists(), proc.stderr.read()
    left = _view_files(out)
    assert "view_2" not in left          # killed before the end
    for view, files in left.items():      # whatever is there is complete (the marker is written last)
        assert "job.json" in files
        for name in files:
            if name.endswith(".npy"):
                np.load(out / view / name)
            elif name.endswith(".png"):
                iio.imread(out / view / name)
    result = wr.render_many(_jobs(mesh_path), out, workers=0, progress=False)
    assert "view_0" in result.skipped and "view_2" in result.done
    _assert_same_views(reference, out, ["view_0", "view_1", "view_2"])
    assert not os.path.exists(out / ".partial")


# -- fork ---------------------------------------------------------------------------------------------
def _use_in_child(renderer: wr.Renderer, what: str, queue) -> None:
    try:
        if what == "render":
            renderer.render(wr.Scene(), wr.Camera.look_at((0, 0, 3), width=8, height=8))
        elif what == "new":
            wr.Renderer()
        renderer.close()            # nothing to release in the child: no error, no hang
        queue.put("no error")
    except RuntimeError as exc:
        queue.put(str(exc))


@pytest.mark.parametrize("what", ["render", "new"])
def test_a_renderer_in_a_forked_child_raises_at_once(renderer, what):
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    start = time.time()
    child = ctx.Process(target=_use_in_child, args=(renderer, what, queue))
    child.start()
    child.join(30)
    alive = child.is_alive()
    if alive:
        child.kill()
    assert not alive, "the child hung"
    assert time.time() - start < 30
    message = queue.get(timeout=5)
    assert "forked from one that had opened a wgraster Renderer" in message and "'spawn'" in message
    renderer.render(wr.Scene(), wr.Camera.look_at((0, 0, 3), width=8, height=8))   # the parent's still works


# -- bad input ----------------------------------------------------------------------------------------
def test_a_job_file_with_bad_lines(mesh_path, tmp_path):
    lines = [
        json.dumps({"id": "a", "scene": mesh_path, "camera": {"azimuth": 0, "elevation": 10}}),
        "{not json",
        json.dumps({"id": "b", "scene": mesh_path}),
        "",
        "# a comment",
        json.dumps({"id": "c", "scene": mesh_path, "camera": {"azimuth": 0}, "colour": 1}),
        json.dumps({"id": "a", "scene": mesh_path, "camera": {"eye": [0, 0, 3]}}),
        json.dumps({"id": "../x", "scene": mesh_path, "camera": {"eye": [0, 0, 3]}}),
        json.dumps({"scene": "ico.ply", "camera": {"eye": [0, 0, 3], "zoom": 2}}),
        json.dumps({"scene": os.path.basename(mesh_path), "camera": {"eye": [0, 0, 3]}, "outputs": ["depth"]}),
        json.dumps({"scene": mesh_path, "camera": {"eye": [0, 0, 3]}, "outputs": ["albedo"]}),
    ]
    path = tmp_path / "jobs.jsonl"
    path.write_text("\n".join(lines) + "\n")
    jobs, errors = batch.read_jobs(path)
    assert [j.id for j in jobs] == ["a", "000010"]
    assert jobs[1].scene == os.path.join(str(tmp_path), os.path.basename(mesh_path))   # relative to the file
    assert jobs[1].outputs == ("depth",)
    got = {e.line: e.error for e in errors}
    assert sorted(got) == [2, 3, 6, 7, 8, 9, 11]
    assert got[2].startswith("not JSON") and "missing ['camera']" in got[3] and "unknown keys ['colour']" in got[6]
    assert "already used on line 1" in got[7] and "job id '../x'" in got[8]
    assert "unknown camera keys ['zoom']" in got[9] and "unknown or no outputs ['albedo']" in got[11]


def test_the_cli_runs_the_good_jobs_and_names_the_bad(mesh_path, reference, tmp_path, capsys):
    lines = [json.dumps({"id": f"view_{i}", "scene": mesh_path,
                         "camera": {"azimuth": 50.0 * i, "elevation": 15, "width": SIZE, "height": SIZE}})
             for i in range(3)]
    lines.insert(1, '{"id": "broken", ')
    lines.append(json.dumps({"id": "lost", "scene": "missing.ply", "camera": {"azimuth": 0, "elevation": 0}}))
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("\n".join(lines) + "\n")
    code = main(["batch", str(jobs), "--out", str(tmp_path / "out"), "--workers", "0"])
    err = capsys.readouterr().err
    assert code == 1
    assert f"{jobs}: line 2: not JSON" in err
    assert f"job lost: FileNotFoundError: scene file not found: {tmp_path / 'missing.ply'}" in err
    assert "2 of 5 jobs failed" in err
    _assert_same_views(reference, tmp_path / "out")


def test_an_unwritable_output_directory_is_named(mesh_path, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OSError, match=f"output directory {blocker / 'out'} is not writable"):
        wr.render_many(_jobs(mesh_path), blocker / "out", workers=0, progress=False)
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text(json.dumps({"scene": mesh_path, "camera": {"eye": [0, 0, 3]}}) + "\n")
    assert main(["batch", str(jobs), "--out", str(blocker / "out"), "--workers", "0"]) == 2
    assert f"output directory {blocker / 'out'} is not writable" in capsys.readouterr().err
    assert main(["batch", str(tmp_path / "none.jsonl"), "--out", str(tmp_path / "o")]) == 2
    assert main(["batch", str(jobs), "--out", str(tmp_path / "o"), "--scheduler", "slurm://x"]) == 2


def test_render_many_refuses_bad_arguments(mesh_path, tmp_path):
    jobs = _jobs(mesh_path) + _jobs(mesh_path, 1)
    with pytest.raises(ValueError, match=r"job ids must be unique; repeated: \['view_0'\]"):
        wr.render_many(jobs, tmp_path, workers=0)
    with pytest.raises(ValueError, match="either executor= or workers="):
        wr.render_many([], tmp_path, workers=1, executor=object())
    with pytest.raises(ValueError, match=r"unknown or no outputs \['albedo'\]"):
        wr.render_many([], tmp_path, outputs="albedo")
    with pytest.warns(UserWarning, match="lp_threads applies to its own worker processes only"):
        wr.render_many([], tmp_path / "none", workers=0, lp_threads=1, progress=False)
    with pytest.raises(ValueError, match="job id 'a/b'"):
        wr.Job("a/b", mesh_path, {"eye": [0, 0, 3]})
    with pytest.raises(TypeError, match="camera must be a wgraster.Camera or a camera spec"):
        wr.Job("a", mesh_path, [0, 0, 3])
    with pytest.raises(ValueError, match="a camera needs 'eye'"):
        wr.Job("a", mesh_path, {"position": [0, 0, 3]})


def test_orbit_command_writes_a_turntable(mesh_path, reference, tmp_path, capsys):
    out = tmp_path / "orbit"
    assert main(["orbit", mesh_path, "--views", "3", "--size", f"{SIZE}x{SIZE}", "--elevation", "15",
                 "--out", str(out), "--workers", "0"]) == 0
    assert sorted(_view_files(out)) == ["view_000", "view_001", "view_002"]
    cam = json.load(open(out / "view_001" / "camera.json"))
    want = wr.Camera.orbit(wr.Scene.load(mesh_path), 3, elevation=15, width=SIZE, height=SIZE)[1]
    np.testing.assert_array_equal(cam["view_matrix"], want.view_matrix)
    assert main(["orbit", mesh_path, "--views", "0", "--out", str(out)]) == 2
    assert main(["orbit", mesh_path, "--seed", "3", "--out", str(out)]) == 2


# -- saving -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("shape, dtype", [((9, 7), np.uint8), ((9, 7, 3), np.uint8), ((9, 7, 4), np.uint8),
                                          ((9, 7), np.uint16), ((1, 1, 4), np.uint8), ((300, 2), np.uint16)])
def test_png_bytes_decode_to_the_same_pixels(shape, dtype):
    rng = np.random.default_rng(3)
    image = rng.integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype)
    data = png_bytes(image)
    assert np.array_equal(iio.imread(io.BytesIO(data)), image)
    with Image.open(io.BytesIO(data)) as im:            # Pillow verifies every chunk's CRC
        im.verify()
    assert png_bytes(image) == data                     # deterministic


def test_png_bytes_refuses_what_it_does_not_write():
    for image in (np.zeros((2, 2), np.float32), np.zeros((2, 2, 2), np.uint8), np.zeros((2, 2, 3), np.uint16)):
        with pytest.raises(ValueError, match="png_bytes takes"):
            png_bytes(image)


def test_the_local_default_follows_the_cores():
    """Below 16 cores this process renders (lavapipe's threads already use every core); from
    there one worker process per 8 cores."""
    assert [batch.local_workers(c) for c in (1, 2, 8, 15, 16, 24, 64)] == [0, 0, 0, 0, 2, 3, 8]


def test_default_key_light_makes_pbr_as_bright_as_phong_of_kd_1():
    """camera_lights gives PBR scenes a key light of irradiance pi (their diffuse BRDF is
    albedo / pi): a white diffuse PBR plane lit head-on shows the Phong plane's kd = 1 value."""
    from wgraster.batch import camera_lights

    plane = wr.Mesh.from_arrays([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2), (0, 2, 3)])
    cam = wr.Camera.look_at((0, 0, 3), (0, 0, 0), width=32, height=32)
    values = {}
    for mat in (wr.Material(shading="pbr", color=(1, 1, 1), metallic=0.0, roughness=1.0),
                wr.Material(color=(1, 1, 1), ka=0.0, kd=1.0, ks=0.0)):
        scene = wr.Scene()
        scene.add(plane, material=mat)
        lights = camera_lights(cam, scene)
        key = next(li for li in lights if isinstance(li, wr.DirectionalLight))
        assert key.intensity == pytest.approx(np.pi if mat.shading == "pbr" else 1.0)
        key.direction = (0.0, 0.0, -1.0)            # head-on
        scene.add(key)
        with wr.Renderer() as r:
            values[mat.shading] = r.render(scene, cam, outputs="color_linear").color_linear[16, 16, :3]
    # PBR's diffuse lobe is (1 - F) c / pi: within Schlick's F at normal incidence (0.04) of Phong's
    np.testing.assert_allclose(values["pbr"], values["phong"], rtol=0.05)
    assert np.all(values["pbr"] < values["phong"])
