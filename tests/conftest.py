"""Shared fixtures. One Renderer per test session keeps pipeline compiles to a minimum."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from reference import rasterize

import wgraster as wr

ARTIFACTS = os.path.join(os.path.dirname(__file__), "..", "test-artifacts")


# -- slow tests: skipped by default, run with --slow or in CI ---------------------------------
def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--slow", action="store_true", default=False,
                     help="also run the tests marked slow (as CI does: environment variable CI set)")


def run_slow(config: pytest.Config) -> bool:
    """Slow tests run with ``--slow``, or when the environment variable CI is set to anything
    but "", "0" or "false" (CI runs ``bash .ci/run`` with CI=true)."""
    return config.getoption("--slow") or os.environ.get("CI", "").strip().lower() not in ("", "0", "false")


def pytest_report_header(config: pytest.Config) -> str:
    return "slow tests: " + ("run" if run_slow(config) else "skipped (run them with --slow or CI=true)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if run_slow(config):
        return
    skip = pytest.mark.skip(reason="slow: run with --slow (or CI=true), e.g. ./run.sh test --slow")
    for item in items:
        if item.get_closest_marker("slow") is not None:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def renderer() -> wr.Renderer:
    with wr.Renderer() as r:
        yield r


@pytest.fixture(scope="session")
def renderer32() -> wr.Renderer:
    """The path without 64-bit atomics, forced."""
    with wr.Renderer(vis64=False) as r:
        yield r


def ndc_camera(width: int, height: int) -> wr.Camera:
    """Identity view and projection: mesh positions are clip-space (x, y, z) with w = 1."""
    return wr.Camera(np.eye(4), np.eye(4), width, height, near=0.0, far=1.0, orthographic=True)


def soup_scene(tris: np.ndarray, double_sided: bool = True) -> wr.Scene:
    """A scene with one mesh whose triangle i has the three (x, y, z) vertices tris[i]."""
    tris = np.asarray(tris, dtype=np.float64)
    faces = np.arange(3 * len(tris)).reshape(-1, 3)
    scene = wr.Scene()
    scene.add(wr.Mesh.from_arrays(tris.reshape(-1, 3), faces),
              material=wr.Material(double_sided=double_sided, shading="flat"))
    return scene


def clip_of(tris: np.ndarray) -> np.ndarray:
    """(T, 3, 3) clip-space (x, y, z) triangles as (T, 3, 4) float32 with w = 1."""
    return np.concatenate([tris, np.ones(tris.shape[:2] + (1,))], -1).astype(np.float32)


def check_ids(renderer: wr.Renderer, tris: np.ndarray, name: str, width: int, height: int,
              double_sided: bool = True):
    """Render the soup ``tris`` through the identity camera and require the triangle-id
    buffer to equal the NumPy reference's (a diff image on failure); returns the reference."""
    frame = renderer.render(soup_scene(tris, double_sided), ndc_camera(width, height),
                            outputs=("triangle_id",))
    ref = rasterize(clip_of(tris), width, height, cull_back=np.full(len(tris), not double_sided))
    got = frame.triangle_id
    if not np.array_equal(got, ref.ids):
        path = save_diff(name, got, ref.ids)
        bad = np.argwhere(got != ref.ids)
        pytest.fail(f"{len(bad)} pixels differ from the reference, e.g. {bad[:5].tolist()}; diff: {path}")
    return ref


def save_diff(name: str, got: np.ndarray, want: np.ndarray) -> str:
    """Write a red/green image of where two id buffers differ; returns its path."""
    import imageio.v3 as iio

    os.makedirs(ARTIFACTS, exist_ok=True)
    img = np.zeros(got.shape + (3,), np.uint8)
    img[(got >= 0)] = 60
    img[(got != want) & (got >= 0)] = (255, 0, 0)
    img[(got != want) & (got < 0)] = (0, 255, 0)
    path = os.path.join(ARTIFACTS, f"{name}.png")
    iio.imwrite(path, img)
    return path


def load_benchmark(name: str) -> ModuleType:
    """The script ``benchmarks/<name>.py`` as a module (benchmarks/ is not a package)."""
    path = Path(__file__).resolve().parent.parent / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module      # as an import would (dataclasses look their module up there)
    spec.loader.exec_module(module)
    return module
