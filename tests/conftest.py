"""Shared fixtures. One Renderer per test session keeps pipeline compiles to a minimum."""

from __future__ import annotations

import os

import numpy as np
import pytest

import wgraster as wr

ARTIFACTS = os.path.join(os.path.dirname(__file__), "..", "test-artifacts")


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
