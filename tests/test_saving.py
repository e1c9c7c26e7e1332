"""Saving is loss-free: every file is written to a temporary name and renamed when whole, so a
full disk or a directory in the way leaves complete files or none, never a truncated one."""

from __future__ import annotations

import errno
import json
import os
import subprocess

import imageio.v3 as iio
import numpy as np
import pytest

import wgraster as wr
import wgraster.frame as frame_module

H, W = 48, 48


def _frame() -> wr.Frame:
    """A frame of incompressible made-up outputs: about 110 KiB over ten files."""
    rng = np.random.default_rng(7)
    depth = rng.uniform(1, 10, (H, W)).astype(np.float32)
    depth[:4] = np.inf
    normal = rng.normal(size=(H, W, 3)).astype(np.float32)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return wr.Frame(
        camera=wr.Camera.look_at(eye=(0, 0, 5), width=W, height=H),
        color=rng.integers(0, 256, (H, W, 4), dtype=np.uint8),
        color_linear=rng.random((H, W, 4), dtype=np.float32), depth=depth, normal=normal,
        triangle_id=rng.integers(-1, 1000, (H, W), dtype=np.int32),
        instance_id=rng.integers(-1, 3, (H, W), dtype=np.int32),
        timings={"total": 1.0}, meta={"device": "test"})


def _load(path: str):
    """The content of a saved file; raises if the file is not whole."""
    if path.endswith(".npy"):
        return np.load(path)
    if path.endswith(".png"):
        return iio.imread(path)
    with open(path) as fh:
        return json.load(fh)


def _same(a, b) -> bool:
    return np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, object]:
    """Each output file's name -> its content, saved where nothing goes wrong."""
    folder = tmp_path_factory.mktemp("reference")
    return {os.path.basename(p): _load(p) for p in _frame().save_outputs(folder)}


def _check_left_over(folder, reference) -> list[str]:
    """Every file left in ``folder`` is whole and equal to the reference; no temporary
    files remain. Returns the names present."""
    names = sorted(os.listdir(folder))
    assert not [n for n in names if n.endswith(".tmp")], names
    for name in names:
        assert _same(_load(os.path.join(folder, name)), reference[name]), name
    return names


def test_a_directory_in_the_way_is_refused_before_anything_is_written(tmp_path):
    (tmp_path / "depth.npy").mkdir()
    with pytest.raises(IsADirectoryError, match=r"depth\.npy is a directory"):
        _frame().save_outputs(tmp_path)
    assert os.listdir(tmp_path) == ["depth.npy"]


def test_a_directory_in_the_way_of_save(tmp_path):
    (tmp_path / "x.png").mkdir()
    with pytest.raises(IsADirectoryError, match=r"could not write .*x\.png"):
        _frame().save(tmp_path / "x.png")
    assert os.listdir(tmp_path) == ["x.png"]     # no temporary file left beside it


def test_a_directory_appearing_midway_leaves_whole_files(tmp_path, monkeypatch, reference):
    """A directory that appears after the check (another process) stops the save at that file;
    the files before it are whole, and nothing is left of that file."""
    real = frame_module._write_atomically

    def write(path, fn):
        if path.endswith("normal.npy"):
            os.mkdir(path)
        real(path, fn)

    monkeypatch.setattr(frame_module, "_write_atomically", write)
    with pytest.raises(IsADirectoryError, match=r"could not write .*normal\.npy"):
        _frame().save_outputs(tmp_path)
    os.rmdir(tmp_path / "normal.npy")
    assert _check_left_over(tmp_path, reference) == [
        "color.png", "color_linear.npy", "depth.npy", "depth_mm.png"]


def test_a_failing_write_keeps_the_old_file_and_cleans_up(tmp_path, monkeypatch, reference):
    """np.save fails half-way through (ENOSPC): the previous depth.npy under that name is
    untouched, the half-written temporary file is removed, the earlier files are whole."""
    old = np.arange(6, dtype=np.float32)
    np.save(tmp_path / "depth.npy", old)
    real_save = np.save

    def save(fh, a, *args, **kwargs):
        if a.dtype == np.float32 and a.ndim == 2:   # depth
            fh.write(b"\x93NUMPY half of it")
            raise OSError(errno.ENOSPC, "No space left on device")
        real_save(fh, a, *args, **kwargs)

    monkeypatch.setattr(np, "save", save)
    with pytest.raises(OSError, match=r"could not write .*depth\.npy: No space left on device") as info:
        _frame().save_outputs(tmp_path)
    assert info.value.errno == errno.ENOSPC
    assert np.array_equal(np.load(tmp_path / "depth.npy"), old)
    names = sorted(os.listdir(tmp_path))
    assert names == ["color.png", "color_linear.npy", "depth.npy"]
    for name in ("color.png", "color_linear.npy"):
        assert _same(_load(str(tmp_path / name)), reference[name])


@pytest.fixture
def tiny_filesystem(tmp_path):
    """A 64 KiB tmpfs (needs root, as here): too small for the frame's ~110 KiB."""
    mount = tmp_path / "tiny"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs to fill (needs root): {done.stderr.strip()}")
    try:
        yield mount
    finally:   # lazily: a file a failed save left open must not keep the mount
        subprocess.run(["umount", "--lazy", str(mount)], check=True)


def test_a_full_filesystem_leaves_complete_files_or_none(tiny_filesystem, reference):
    with pytest.raises(OSError, match="could not write .*: No space left on device") as info:
        _frame().save_outputs(tiny_filesystem)
    assert info.value.errno == errno.ENOSPC
    names = _check_left_over(tiny_filesystem, reference)
    assert names and "meta.json" not in names   # some files made it; the view is marked incomplete
