"""Many views: render jobs (a scene, a camera, outputs, an id) into one folder per view, over
this process, a local spawn process pool or any ``concurrent.futures.Executor`` (Dask's
``Client.get_executor()``, ``wgraster.ray_adapter.RayExecutor``), resumably and loss-free.

Layout of an output directory::

    DIR/<id>/           color.png, depth.npy, ... (Frame.save_outputs), job.json (the done marker)
    DIR/manifest.jsonl  one JSON line per finished job: done (with timings) or failed (with the error)
    DIR/.partial/       views being written (removed at the start of the next run)
    DIR/.scenes/        Scene objects of jobs, pickled once for the workers

A view is written into ``.partial/`` and renamed to ``DIR/<id>`` when whole, ``job.json``
last; a re-run skips every job whose ``job.json`` holds the hash of the same job (scene
content, camera, outputs, wgraster version) and redoes the rest.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import fcntl
import hashlib
import json
import math
import multiprocessing
import os
import pickle
import re
import secrets
import shutil
import sys
import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import __version__
from .camera import Camera, turn_from_y, view_direction
from .frame import OUTPUTS, Frame, _write_atomically
from .renderer import DEFAULT_OUTPUTS, Renderer
from .samples import check_samples
from .scene import AmbientLight, DirectionalLight, Scene

MANIFEST = "manifest.jsonl"
MARKER = "job.json"
PARTIAL = ".partial"
SCENES = ".scenes"
LOCK = ".lock"
PICKLE_SUFFIXES = (".pickle", ".pkl")
ID_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,199}")
SCENE_CACHE = 4          # scenes a worker keeps loaded (by path, mtime and size)
CHUNK_MAX = 8            # views of one scene per task (each saved while the next renders)

# The local default (docs/batch.md, Measurements): below LOCAL_POOL_MIN_CORES cores, this
# process, whose lavapipe threads already use every core for one frame; from there, one
# worker process per LOCAL_CORES_PER_WORKER cores.
LOCAL_POOL_MIN_CORES = 16
LOCAL_CORES_PER_WORKER = 8


def local_workers(cores: int | None = None) -> int:
    """The default number of local worker processes for a machine of ``cores`` cores
    (default: this one's): 0 (render in this process) below ``LOCAL_POOL_MIN_CORES``, else
    one per ``LOCAL_CORES_PER_WORKER`` cores."""
    cores = cores or os.cpu_count() or 1
    return 0 if cores < LOCAL_POOL_MIN_CORES else cores // LOCAL_CORES_PER_WORKER


# -- jobs --------------------------------------------------------------------------------------
CAMERA_KINDS = {
    # keys that pick a kind of camera spec -> the keys that kind takes
    "look_at": ({"eye"}, {"eye", "target", "up", "fov_y", "width", "height", "near", "far"}),
    "orbit": ({"azimuth", "elevation"}, {"azimuth", "elevation", "up", "fov_y", "width", "height", "margin"}),
    "matrices": ({"view_matrix", "projection_matrix"}, None),   # Camera.to_dict(); other keys ignored
}


def _camera_kind(spec: dict) -> str:
    """Which kind of camera spec ``spec`` is (``CAMERA_KINDS``); ValueError naming bad keys."""
    for kind, (picks, allowed) in CAMERA_KINDS.items():
        if picks & spec.keys():
            unknown = sorted(spec.keys() - allowed) if allowed is not None else []
            if unknown:
                raise ValueError(f"unknown camera keys {unknown} for a {kind} camera; it takes {sorted(allowed)}")
            return kind
    raise ValueError("a camera needs 'eye' (look-at), 'azimuth'/'elevation' (orbit) or 'view_matrix' and "
                     f"'projection_matrix' (Camera.to_dict()); got keys {sorted(spec)}")


def resolve_camera(spec: Camera | dict, scene: Scene) -> Camera:
    """The camera of a job: a ``Camera`` as it is, or a spec (see docs/batch.md): a look-at
    (``eye``, optional ``target`` defaulting to the scene's centre, ``up``, ``fov_y``, size;
    near and far bracket the scene unless given), an orbit position (``azimuth``,
    ``elevation``, framing the scene as ``Camera.orbit`` does) or ``Camera.to_dict()``."""
    if isinstance(spec, Camera):
        return spec
    kind = _camera_kind(spec)
    if kind == "matrices":
        return Camera.from_dict(spec)
    size = {"width": spec.get("width", 640), "height": spec.get("height", 480)}
    up = spec.get("up", (0, 1, 0))
    centre, radius = scene.bounding_sphere()
    if kind == "orbit":
        direction = view_direction(turn_from_y(up), float(spec.get("azimuth", 0.0)), float(spec.get("elevation", 0.0)))
        return Camera.framing(centre, radius, **size, fov_y=spec.get("fov_y", 45.0), up=up,
                              margin=spec.get("margin", 1.1), direction=direction)
    if ("near" in spec) != ("far" in spec):
        raise ValueError("a look-at camera takes both near and far, or neither (then they bracket the scene)")
    if "near" in spec:
        return Camera.look_at(spec["eye"], spec.get("target", centre), up, spec.get("fov_y", 45.0), **size,
                              near=spec["near"], far=spec["far"])
    return Camera.framing(centre, radius, **size, fov_y=spec.get("fov_y", 45.0), up=up, eye=spec["eye"],
                          target=spec.get("target"))


@dataclass
class Job:
    """One view to render: ``scene`` (a file path: a mesh that ``load_scene`` reads, or a
    pickled ``Scene``; or a ``Scene`` object), ``camera`` (a ``Camera`` or a camera spec,
    ``resolve_camera``), ``outputs`` (``OUTPUTS`` names; ``None``: those ``render_many`` is
    given), ``id`` (the name of its folder: letters, digits, ``_``, ``.``, ``-``) and
    ``samples`` (anti-aliasing samples per pixel, ``Renderer.render``)."""

    id: str
    scene: str | os.PathLike | Scene
    camera: Camera | dict
    outputs: tuple[str, ...] | None = None
    samples: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not ID_PATTERN.fullmatch(self.id):
            raise ValueError(f"job id {self.id!r} must be 1..200 letters, digits, '_', '.' or '-', not starting "
                             "with '.' or '-' (it names the job's folder)")
        if isinstance(self.scene, os.PathLike):
            self.scene = os.fspath(self.scene)
        if not isinstance(self.scene, str | Scene):
            raise TypeError(f"job {self.id}: scene must be a file path or a wgraster.Scene, "
                            f"got {type(self.scene).__name__}")
        if isinstance(self.camera, dict):
            _camera_kind(self.camera)
        elif not isinstance(self.camera, Camera):
            raise TypeError(f"job {self.id}: camera must be a wgraster.Camera or a camera spec (dict), "
                            f"got {type(self.camera).__name__}")
        if self.outputs is not None:
            self.outputs = _outputs(self.outputs, f"job {self.id}")
        try:
            self.samples = check_samples(self.samples)
        except ValueError as exc:
            raise ValueError(f"job {self.id}: {exc}") from None


def _outputs(outputs: str | Iterable[str], what: str) -> tuple[str, ...]:
    names = tuple(dict.fromkeys((outputs,) if isinstance(outputs, str) else outputs))
    unknown = [o for o in names if o not in OUTPUTS]
    if unknown or not names:
        raise ValueError(f"{what}: unknown or no outputs {unknown or list(names)}; choose from {list(OUTPUTS)}")
    return names


@dataclass
class JobLineError:
    """A line of a job file that is not a job: its number and why."""

    line: int
    error: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.error}"


JOB_KEYS = {"id", "scene", "camera", "outputs", "samples"}


def read_jobs(path: str | os.PathLike) -> tuple[list[Job], list[JobLineError]]:
    """The jobs of a JSON-lines job file (docs/batch.md), and an error naming each line that
    is not a valid job (the others are still returned). Blank lines and lines starting with
    ``#`` are skipped; a relative scene path is relative to the job file's folder; a line
    without ``id`` gets its line number, zero-padded (``000007``)."""
    path = os.fspath(path)
    base = os.path.dirname(os.path.abspath(path))
    jobs: list[Job] = []
    errors: list[JobLineError] = []
    seen: dict[str, int] = {}
    with open(path, encoding="utf-8") as fh:
        for number, text in enumerate(fh, 1):
            text = text.strip()
            if not text or text.startswith("#"):
                continue
            try:
                try:
                    data = json.loads(text)
                except json.JSONDecodeError as exc:
                    raise ValueError(f"not JSON: {exc}") from None
                if not isinstance(data, dict):
                    raise ValueError(f"a job is a JSON object, got {type(data).__name__}")
                unknown = sorted(data.keys() - JOB_KEYS)
                missing = sorted({"scene", "camera"} - data.keys())
                if unknown or missing:
                    raise ValueError("; ".join(([f"unknown keys {unknown} (a job has {sorted(JOB_KEYS)})"]
                                                if unknown else []) + ([f"missing {missing}"] if missing else [])))
                if not isinstance(data["scene"], str) or not isinstance(data["camera"], dict):
                    raise ValueError("'scene' must be a path (string) and 'camera' an object")
                job_id = data.get("id", f"{number:06d}")
                if job_id in seen:
                    raise ValueError(f"job id {job_id!r} is already used on line {seen[job_id]}")
                job = Job(id=job_id, scene=os.path.join(base, data["scene"]), camera=data["camera"],
                          outputs=data.get("outputs"), samples=data.get("samples", 1))
            except (ValueError, TypeError) as exc:
                errors.append(JobLineError(number, str(exc)))
                continue
            seen[job.id] = number
            jobs.append(job)
    return jobs, errors


# -- scenes ------------------------------------------------------------------------------------
def load_scene(path: str) -> tuple[Scene, bool]:
    """The scene of a job's file: a pickled ``Scene`` (``.pickle`` / ``.pkl``; only load
    pickles you trust), rendered as it is, or an asset file read by ``Scene.load``; and
    whether it gets the default lights (``camera_lights``, following each camera): an asset
    file's scene gets them when the file has no lights."""
    if path.lower().endswith(PICKLE_SUFFIXES):
        with open(path, "rb") as fh:
            scene = pickle.load(fh)
        if not isinstance(scene, Scene):
            raise TypeError(f"{path} holds a {type(scene).__name__}, not a wgraster.Scene")
        return scene, False
    scene = Scene.load(path)
    return scene, not scene.lights


def camera_lights(camera: Camera, scene: Scene | None = None) -> list[DirectionalLight | AmbientLight]:
    """The default lights of an unlit scene (``load_scene``, ``wgraster render MESH``): a key
    light from the camera's side, above and to the right of it in the camera's own axes (so
    it follows the camera and its up vector), and a dim ambient light. The key light's
    irradiance is 1, or pi when ``scene`` has PBR materials: their diffuse reflection is
    albedo / pi (docs/materials.md), so they show as bright as Phong ones of ``kd = 1``."""
    right, up, back = camera.view_matrix[:3, :3]   # the rows: camera axes in world space
    pbr = scene is not None and any(n.material is not None and n.material.shading == "pbr" for n in scene.nodes)
    return [DirectionalLight(direction=-(0.4 * right + 0.6 * up + back), intensity=math.pi if pbr else 1.0),
            AmbientLight(intensity=0.2)]


def _file_key(path: str) -> tuple[str, int, int]:
    st = os.stat(path)
    return os.path.abspath(path), st.st_mtime_ns, st.st_size


def file_digest(path: str) -> str:
    """SHA-256 of a file's bytes (files it refers to, such as textures, are not read)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def scene_digest(scene: Scene) -> str:
    """SHA-256 of what a ``Scene`` object renders from: every public attribute and settable
    property of its objects, recursively (arrays by dtype, shape and bytes; shared objects
    once), without the ``version`` counters that identify uploaded copies in one process."""
    h = hashlib.sha256()
    memo: dict[int, int] = {}

    def walk(obj: Any) -> None:
        if obj is None or isinstance(obj, bool | int | float | str | bytes | np.generic):
            h.update(repr((type(obj).__name__, obj)).encode())
        elif isinstance(obj, np.ndarray):
            h.update(f"ndarray {obj.dtype.str} {obj.shape}".encode())
            h.update(np.ascontiguousarray(obj).data)
        elif isinstance(obj, list | tuple):
            h.update(f"{type(obj).__name__} {len(obj)}".encode())
            for x in obj:
                walk(x)
        elif isinstance(obj, dict):
            h.update(f"dict {len(obj)}".encode())
            for k in sorted(obj, key=repr):
                walk(k)
                walk(obj[k])
        elif id(obj) in memo:
            h.update(f"ref {memo[id(obj)]}".encode())
        else:
            memo[id(obj)] = len(memo)
            cls = type(obj)
            h.update(f"{cls.__module__}.{cls.__qualname__}".encode())
            names = {k for k in getattr(obj, "__dict__", ()) if not k.startswith("_") and k != "version"}
            names |= {k for k in dir(cls) if isinstance(getattr(cls, k, None), property) and getattr(cls, k).fset}
            for k in sorted(names):
                h.update(k.encode())
                walk(getattr(obj, k))

    walk(scene)
    return h.hexdigest()


def job_hash(job: Job, scene_id: str, outputs: tuple[str, ...], previews: bool) -> str:
    """The hash a finished job's marker holds: wgraster's version, the scene's content
    digest, the camera (its matrices, or its spec), the outputs, the samples per pixel (when
    more than one) and whether previews are saved."""
    camera = job.camera.to_dict() if isinstance(job.camera, Camera) else job.camera
    extra = {"samples": job.samples} if job.samples != 1 else {}
    text = json.dumps({"wgraster": __version__, "scene": scene_id, "camera": camera, "outputs": list(outputs),
                       "previews": previews, **extra},
                      sort_keys=True, default=lambda v: np.asarray(v).tolist())
    return hashlib.sha256(text.encode()).hexdigest()


# -- the worker's side -------------------------------------------------------------------------
@dataclass
class Task:
    """What a worker needs for one view: the job (its scene a path, or a Scene object when
    the work stays in this process), the outputs, the hash for its marker and the scene's
    content digest (recorded in the marker), and whether to save the preview images
    (``Frame.save_outputs``)."""

    job: Job
    outputs: tuple[str, ...]
    hash: str
    scene_id: str
    previews: bool


class _WorkerState(threading.local):
    """One renderer and a few loaded scenes per worker thread, made on first use."""

    def __init__(self) -> None:
        self.renderer: Renderer | None = None
        self.device: str | None = None
        self.scenes: OrderedDict[tuple, tuple[Scene, bool]] = OrderedDict()

    def get_renderer(self, device: str | None) -> Renderer:
        if self.renderer is None or self.device != device:
            if self.renderer is not None:
                self.renderer.close()
            self.renderer, self.device = Renderer(device), device
        return self.renderer

    def scene(self, source: str | Scene) -> tuple[Scene, bool]:
        if isinstance(source, Scene):
            return source, False
        if not os.path.isfile(source):
            raise FileNotFoundError(f"scene file not found: {source}")
        key = _file_key(source)
        if key not in self.scenes:
            self.scenes[key] = load_scene(source)
            while len(self.scenes) > SCENE_CACHE:
                self.scenes.popitem(last=False)
        self.scenes.move_to_end(key)
        return self.scenes[key]


_worker = _WorkerState()


def _init_worker(lp_threads: int | None) -> None:
    """A local pool worker's start: lavapipe's thread count, read when the device opens."""
    if lp_threads is not None:
        os.environ["LP_NUM_THREADS"] = str(lp_threads)


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def _write_view(frame: Frame, task: Task, out_dir: str) -> dict:
    """Save ``frame`` as the view folder of ``task``: into ``.partial/``, the marker last, then
    renamed over any older folder of that id. Returns the marker's record."""
    t0 = time.perf_counter()
    partial = os.path.join(out_dir, PARTIAL, f"{task.job.id}.{secrets.token_hex(4)}")
    final = os.path.join(out_dir, task.job.id)
    try:
        frame.timings = {}     # timings go to the manifest: every file of a view is the same bytes, run after run
        files = [os.path.basename(p) for p in frame.save_outputs(partial, previews=task.previews)]
        record = {"id": task.job.id, "hash": task.hash, "wgraster": __version__, "scene": task.scene_id,
                  "outputs": list(task.outputs), "files": sorted(files + [MARKER])}
        text = json.dumps(record, indent=1).encode()
        _write_atomically(os.path.join(partial, MARKER), lambda fh: fh.write(text))
        if os.path.isdir(final):   # an older view of this id (another hash, or resume=False)
            old = partial + ".old"
            os.rename(final, old)
            os.rename(partial, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(partial, final)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return {**record, "save_ms": (time.perf_counter() - t0) * 1e3}


def _running(out_dir: str, job_id: str) -> str:
    """The file that says a worker has started a view and not finished it."""
    return os.path.join(out_dir, PARTIAL, f"{job_id}.running")


def run_tasks(tasks: list[Task], out_dir: str, device: str | None = None) -> list[dict]:
    """Render and save ``tasks`` (one scene, several cameras) with this worker's renderer;
    each view is saved by a second thread while the next one renders. Returns one record per
    task: status ``done`` or ``failed`` (with the error); an error never stops the others.
    While a view is under way its ``.partial/<id>.running`` file exists (so that the driver
    can tell, when a worker dies, which views it was working on). This is what the
    executor's workers run."""
    renderer = _worker.get_renderer(device)
    results: list[dict | None] = [None] * len(tasks)
    with cf.ThreadPoolExecutor(1, thread_name_prefix="wgraster-save") as saver:
        pending: cf.Future | None = None
        index = -1

        def collect() -> None:
            if pending is not None:
                try:
                    results[index] = {"status": "done", **pending.result(), **timing}
                except Exception as exc:
                    results[index] = {"id": tasks[index].job.id, "status": "failed", "error": _error_text(exc)}
                with contextlib.suppress(OSError):
                    os.unlink(_running(out_dir, tasks[index].job.id))

        timing: dict = {}
        for i, task in enumerate(tasks):
            with contextlib.suppress(OSError), open(_running(out_dir, task.job.id), "w"):
                pass
            try:
                scene, unlit = _worker.scene(task.job.scene)
                camera = resolve_camera(task.job.camera, scene)
                if unlit:
                    scene.lights[:] = camera_lights(camera, scene)
                t0 = time.perf_counter()
                frame = renderer.render(scene, camera, task.outputs, samples=task.job.samples)
                render_ms = (time.perf_counter() - t0) * 1e3
            except Exception as exc:
                results[i] = {"id": task.job.id, "status": "failed", "error": _error_text(exc)}
                with contextlib.suppress(OSError):
                    os.unlink(_running(out_dir, task.job.id))
                continue
            collect()
            pending, index, timing = saver.submit(_write_view, frame, task, out_dir), i, {"render_ms": render_ms}
        collect()
    return results


# -- the driver --------------------------------------------------------------------------------
@dataclass
class BatchResult:
    """What ``render_many`` did: ids rendered now, ids skipped as already done, and the error
    of each failed job."""

    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)

    def __str__(self) -> str:
        return f"{len(self.done)} rendered, {len(self.skipped)} already done, {len(self.failed)} failed"


class _Progress:
    """A tqdm bar on a terminal; otherwise a plain line per finished task."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.count, self.failed, self.enabled = total, 0, 0, enabled
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="view", file=sys.stderr)

    def update(self, records: list[dict]) -> None:
        self.count += len(records)
        self.failed += sum(r["status"] == "failed" for r in records)
        if self.bar is not None:
            self.bar.update(len(records))
            self.bar.set_postfix(failed=self.failed, refresh=False)
        elif self.enabled and records:
            print(f"wgraster batch: {self.count}/{self.total} views ({self.failed} failed), last {records[-1]['id']}",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_writable(out_dir: str) -> None:
    try:
        os.makedirs(out_dir, exist_ok=True)
        probe = os.path.join(out_dir, f".probe.{secrets.token_hex(4)}")
        with open(probe, "xb"):
            pass
        os.unlink(probe)
    except OSError as exc:
        raise OSError(exc.errno, f"output directory {out_dir} is not writable: {exc.strerror}") from None


@contextlib.contextmanager
def _locked(out_dir: str) -> Iterator[None]:
    """One run per output directory at a time (an advisory lock on ``DIR/.lock``)."""
    with open(os.path.join(out_dir, LOCK), "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(f"another render_many run is writing {out_dir}") from None
        yield


def _read_marker(out_dir: str, job_id: str) -> dict | None:
    with contextlib.suppress(OSError, ValueError):
        with open(os.path.join(out_dir, job_id, MARKER)) as fh:
            return json.load(fh)
    return None


def _read_manifest(path: str) -> dict[str, dict]:
    records: dict[str, dict] = {}
    with contextlib.suppress(FileNotFoundError), open(path) as fh:
        for line in fh:
            with contextlib.suppress(ValueError):
                record = json.loads(line)
                if isinstance(record, dict) and isinstance(record.get("id"), str):
                    records[record["id"]] = record     # the last line of an id counts
    return records


def _chunks(tasks: list[Task], parallelism: int) -> list[list[Task]]:
    """Tasks grouped by scene (in order), cut into chunks small enough to keep every worker
    busy (about four per worker) and at most ``CHUNK_MAX``."""
    size = max(1, min(CHUNK_MAX, math.ceil(len(tasks) / (4 * parallelism))))
    groups: dict[object, list[Task]] = {}
    for t in tasks:
        groups.setdefault(t.job.scene if isinstance(t.job.scene, str) else id(t.job.scene), []).append(t)
    return [g[i:i + size] for g in groups.values() for i in range(0, len(g), size)]


def _local_pool(workers: int, lp_threads: int | None) -> cf.ProcessPoolExecutor:
    # spawn: a forked child cannot use a device its parent opened (Renderer refuses it)
    return cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_init_worker, initargs=(lp_threads,))


def render_many(jobs: Iterable[Job], out_dir: str | os.PathLike, outputs: str | Iterable[str] = DEFAULT_OUTPUTS, *,
                workers: int | None = None, executor: cf.Executor | None = None, resume: bool = True,
                progress: bool = True, device: str | None = None, lp_threads: int | None = None,
                previews: bool = False) -> BatchResult:
    """Render every job into ``out_dir/<id>/`` and list each finished one in
    ``out_dir/manifest.jsonl``; returns what was done, skipped and failed.

    ``outputs``: of jobs that name none. ``executor``: any ``concurrent.futures.Executor``
    whose workers can import wgraster and reach ``out_dir`` (Dask: ``Client.get_executor()``;
    Ray: ``wgraster.ray_adapter.RayExecutor``); it is used as it is and not shut down.
    Without one, ``workers`` local processes started with ``spawn`` (default
    ``local_workers()``), each with ``lp_threads`` lavapipe threads (default: the
    environment's ``LP_NUM_THREADS``, else the cores shared out among the workers), or for
    ``workers=0`` this process (with the lavapipe threads it has). Each worker keeps one
    ``Renderer`` (on ``device``) and its recent scenes. ``resume``: skip jobs whose folder
    holds the marker of the same job (otherwise every job is rendered again). ``previews``:
    also save ``depth_mm.png`` and ``normal.png`` (``Frame.save_outputs``), which repeat
    ``depth.npy`` and ``normal.npy`` and take about half of the saving time.
    A job that fails is recorded with its error and the others go on; when a local worker
    process dies, the views under way are rendered again one at a time, and the one whose
    worker dies then is recorded as failed (``_run_local``)."""
    jobs = list(jobs)
    default_outputs = _outputs(outputs, "outputs")
    ids = [j.id for j in jobs]
    duplicates = sorted({i for i in ids if ids.count(i) > 1}) if len(set(ids)) < len(ids) else []
    if duplicates:
        raise ValueError(f"job ids must be unique; repeated: {duplicates[:10]}")
    if executor is not None and workers is not None:
        raise ValueError("give either executor= or workers=, not both")
    out_dir = os.path.abspath(os.fspath(out_dir))
    _check_writable(out_dir)
    if executor is None and workers is None:
        workers = local_workers()
    if lp_threads is not None and (executor is not None or workers == 0):
        warnings.warn("render_many: lp_threads applies to its own worker processes only; this process and "
                      "an executor's workers keep the LP_NUM_THREADS they started with", stacklevel=2)
    result = BatchResult()
    with _locked(out_dir):
        shutil.rmtree(os.path.join(out_dir, PARTIAL), ignore_errors=True)
        os.makedirs(os.path.join(out_dir, PARTIAL))
        manifest_path = os.path.join(out_dir, MANIFEST)
        records = _read_manifest(manifest_path)
        in_process = executor is None and workers == 0
        tasks = _plan(jobs, default_outputs, previews, out_dir, in_process, resume, records, result)
        bar = _Progress(len(jobs), progress)
        bar.update([records[j] for j in result.skipped])
        with open(manifest_path, "a") as manifest:
            def finish(done: list[dict]) -> None:
                for record in done:
                    records[record["id"]] = record
                    manifest.write(json.dumps(record) + "\n")
                    if record["status"] == "done":
                        result.done.append(record["id"])
                    else:
                        result.failed[record["id"]] = record["error"]
                manifest.flush()
                bar.update(done)

            try:
                if in_process:
                    for chunk in _chunks(tasks, 1):
                        finish(run_tasks(chunk, out_dir, device))
                elif executor is not None:
                    _run_on(executor, _chunks(tasks, 4), out_dir, device, finish)
                else:
                    n = int(workers)
                    # an LP_NUM_THREADS of the caller's environment is what the workers inherit
                    lp = lp_threads if lp_threads is not None or "LP_NUM_THREADS" in os.environ else \
                        max(1, (os.cpu_count() or 1) // n)
                    _run_local(n, lp, _chunks(tasks, n), out_dir, device, finish)
            finally:
                bar.close()
        with contextlib.suppress(OSError):
            os.rmdir(os.path.join(out_dir, PARTIAL))
        # the manifest compacted: one line per job, this run's jobs first, in job order
        this_run = set(ids)
        order = ids + [i for i in records if i not in this_run]
        text = "".join(json.dumps(records[i]) + "\n" for i in order if i in records).encode()
        _write_atomically(manifest_path, lambda fh: fh.write(text))
    return result


def _plan(jobs: list[Job], outputs: tuple[str, ...], previews: bool, out_dir: str, in_process: bool, resume: bool,
          records: dict[str, dict], result: BatchResult) -> list[Task]:
    """The tasks to run (with their hashes); finished ones go to ``result.skipped``. Scene
    objects are digested once and, for other processes, pickled once into ``.scenes/``."""
    digests: dict[object, str] = {}
    shared: dict[str, str] = {}
    tasks: list[Task] = []
    for job in jobs:
        job_outputs = job.outputs or outputs
        scene = job.scene
        if isinstance(scene, Scene):
            key: object = id(scene)
            if key not in digests:
                digests[key] = "scene-object:" + scene_digest(scene)
            scene_id = digests[key]
            if not in_process:
                if scene_id not in shared:
                    path = os.path.join(out_dir, SCENES, scene_id.split(":")[1][:32] + ".pickle")
                    if not os.path.isfile(path):
                        os.makedirs(os.path.dirname(path), exist_ok=True)
                        data = pickle.dumps(scene, protocol=pickle.HIGHEST_PROTOCOL)
                        _write_atomically(path, lambda fh, data=data: fh.write(data))
                    shared[scene_id] = path
                job = dataclasses.replace(job, scene=shared[scene_id])
        else:
            try:
                key = _file_key(scene)
            except OSError:      # a missing scene: the job fails in its worker, naming the path
                key = scene
            if key not in digests:
                digests[key] = "file:" + file_digest(scene) if isinstance(key, tuple) else "missing:" + scene
            scene_id = digests[key]
        task = Task(job, job_outputs, job_hash(job, scene_id, job_outputs, previews), scene_id, previews)
        done = _done(task, out_dir) if resume else None
        if done is not None:
            result.skipped.append(job.id)
            prior = records.get(job.id)     # the manifest's line (with its timings), if it is this job's
            records[job.id] = prior if prior is not None and prior.get("hash") == task.hash else done
        else:
            tasks.append(task)
    return tasks


def _done(task: Task, out_dir: str) -> dict | None:
    """The done record of a task from its marker, if the view was finished."""
    marker = _read_marker(out_dir, task.job.id)
    return {"status": "done", **marker} if marker is not None and marker.get("hash") == task.hash else None


def _failed(task: Task, out_dir: str, error: str) -> dict:
    """The record of a task whose worker raised: done after all if its marker is there."""
    return _done(task, out_dir) or {"id": task.job.id, "status": "failed", "error": error}


def _run_on(executor: cf.Executor, chunks: list[list[Task]], out_dir: str, device: str | None,
            finish: Callable[[list[dict]], None]) -> None:
    """Every chunk on ``executor``; a chunk whose task raised is recorded job by job."""
    futures = {executor.submit(run_tasks, chunk, out_dir, device): chunk for chunk in chunks}
    for future in cf.as_completed(futures):
        try:
            finish(future.result())
        except Exception as exc:
            finish([_failed(t, out_dir, _error_text(exc)) for t in futures[future]])


def _run_local(workers: int, lp_threads: int | None, chunks: list[list[Task]], out_dir: str, device: str | None,
               finish: Callable[[list[dict]], None]) -> None:
    """Every chunk on a local spawn pool. A worker that dies breaks the pool (and ends its
    other workers): the views no worker had started go to a new pool; those that were under
    way are run again afterwards one at a time, so that a view whose worker dies then is the
    one that killed it, and is recorded as failed."""
    suspects: list[Task] = []
    finished = [0]

    def counted(records: list[dict]) -> None:
        finished[0] += len(records)
        finish(records)

    while chunks:
        before = finished[0]
        with _local_pool(workers, lp_threads) as pool:
            chunks, found = _run_pool(pool, chunks, out_dir, device, counted)
        suspects += found
        if chunks and not found and finished[0] == before:   # workers die before starting any view
            finish([{"id": t.job.id, "status": "failed", "error": "the worker processes died before rendering"}
                    for chunk in chunks for t in chunk])
            chunks = []
    pool = None
    try:
        for task in suspects:
            pool = pool or _local_pool(1, lp_threads)
            _, found = _run_pool(pool, [[task]], out_dir, device, finish)
            if found:
                finish([{"id": task.job.id, "status": "failed",
                         "error": "the worker process died while rendering it (also when rendered alone)"}])
                pool.shutdown(wait=True)
                pool = None
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def _run_pool(pool: cf.ProcessPoolExecutor, chunks: list[list[Task]], out_dir: str, device: str | None,
              finish: Callable[[list[dict]], None]) -> tuple[list[list[Task]], list[Task]]:
    """The chunks on ``pool``; after a worker died: the chunks of views not started, and the
    views that were under way."""
    unstarted: list[list[Task]] = []
    suspects: list[Task] = []
    futures = {pool.submit(run_tasks, chunk, out_dir, device): chunk for chunk in chunks}
    for future in cf.as_completed(futures):
        try:
            finish(future.result())
        except cf.process.BrokenProcessPool:
            rest: list[Task] = []
            for task in futures[future]:
                record = _done(task, out_dir)
                if record is not None:
                    finish([record])
                elif os.path.exists(_running(out_dir, task.job.id)):
                    os.unlink(_running(out_dir, task.job.id))
                    suspects.append(task)
                else:
                    rest.append(task)
            if rest:
                unstarted.append(rest)
        except Exception as exc:
            finish([_failed(t, out_dir, _error_text(exc)) for t in futures[future]])
    return unstarted, suspects


@contextlib.contextmanager
def scheduler_executor(scheduler: str, workers: int | None = None) -> Iterator[cf.Executor | None]:
    """The executor that a ``--scheduler`` names, closed afterwards: ``local`` (None:
    ``render_many``'s own pool), ``dask`` (a local Dask cluster of ``workers`` processes),
    ``dask://HOST:PORT`` (that Dask scheduler), ``ray`` (a local Ray instance, or the cluster
    ``RAY_ADDRESS`` names) or ``ray://HOST:PORT`` (that Ray cluster, through Ray Client); a
    ``RayExecutor`` of ``workers`` actors (default: one per CPU)."""
    kind, sep, address = scheduler.partition("://")
    if kind == "local" and not sep:
        yield None
        return
    if kind not in ("dask", "ray") or (sep and not address):
        raise ValueError(f"unknown scheduler {scheduler!r}; use local, dask, dask://HOST:PORT, ray or ray://HOST:PORT")
    try:
        __import__("distributed" if kind == "dask" else "ray")
    except ImportError:
        raise ValueError(f"the {kind} scheduler needs {kind}: pip install 'wgraster[{kind}]'") from None
    if kind == "dask":
        from distributed import Client, LocalCluster

        with contextlib.ExitStack() as stack:
            if address:
                client = stack.enter_context(Client(f"tcp://{address}"))
            else:
                n = workers or max(1, local_workers())
                cluster = stack.enter_context(LocalCluster(n_workers=n, threads_per_worker=1, dashboard_address=None))
                client = stack.enter_context(Client(cluster))
            yield client.get_executor()
        return
    import ray

    from .ray_adapter import RayExecutor

    started = not ray.is_initialized()
    if started:
        ray.init(address=f"ray://{address}") if address else ray.init(include_dashboard=False)
    executor = RayExecutor(workers)
    try:
        yield executor
    finally:
        executor.shutdown()
        if started:
            ray.shutdown()
