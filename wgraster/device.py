"""Adapter choice, required features and limits, and the "no Vulkan driver" message."""

from __future__ import annotations

import atexit
import os
import shutil
import stat
import tempfile
from dataclasses import dataclass

import wgpu

INSTALL_HINT = (
    "wgraster found no usable Vulkan adapter. On Debian/Ubuntu install the CPU driver "
    "(lavapipe) with:\n    sudo apt-get install -y mesa-vulkan-drivers\n"
    "or install your GPU's Vulkan driver."
)

REQUIRED_FEATURES = ("shader-int64",)
INT64_ATOMICS = "shader-int64-atomic-min-max"   # optional: the 64-bit visibility path
TIMESTAMPS = "timestamp-query"                  # optional: per-pass GPU times
MAPPABLE = "mappable-primary-buffers"           # optional, CPU adapters: outputs mapped directly


class NoAdapterError(RuntimeError):
    """No Vulkan adapter matches the request (or none exists at all)."""


@dataclass(frozen=True)
class DeviceInfo:
    """What the renderer runs on."""

    name: str
    adapter_type: str
    backend: str
    driver: str
    features: frozenset[str]
    vis64: bool  # 64-bit atomicMin/Max visibility buffer in use
    timestamps: bool
    direct_reads: bool  # output buffers are mapped for reading, no staging copy (CPU adapters)

    @property
    def visibility_path(self) -> str:
        if self.vis64:
            return "64-bit atomicMax (depth << 32 | id)"
        return "two-phase 32-bit (depth pass, then id pass)"


def ensure_runtime_dir() -> None:
    """Give this process a private ``XDG_RUNTIME_DIR`` (mode 0700, removed at exit) unless it
    has a valid one: a directory of this user with mode 0700.

    Mesa's Wayland code prints ``error: XDG_RUNTIME_DIR is invalid or not set in the
    environment.`` once per Vulkan driver it loads when the variable is missing, which it is
    in CI, containers and cron jobs; the lines read like failures, though nothing is wrong.
    """
    if os.name != "posix":
        return
    current = os.environ.get("XDG_RUNTIME_DIR")
    if current:
        try:
            st = os.stat(current)
        except OSError:
            st = None
        if (st is not None and stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid()
                and stat.S_IMODE(st.st_mode) == 0o700):
            return
    path = tempfile.mkdtemp(prefix="wgraster-runtime-")   # mkdtemp makes it 0700
    os.environ["XDG_RUNTIME_DIR"] = path
    atexit.register(shutil.rmtree, path, ignore_errors=True)


def _matches(adapter: wgpu.GPUAdapter, want: str) -> bool:
    info = adapter.info
    kind = info.get("adapter_type", "")
    if want == "cpu":
        return kind == "CPU"
    if want == "gpu":
        return kind in ("DiscreteGPU", "IntegratedGPU", "VirtualGPU")
    return want.lower() in info.get("device", "").lower()


def select_adapter(device: str | None = None) -> wgpu.GPUAdapter:
    """Pick a Vulkan adapter: ``"cpu"``, ``"gpu"``, a substring of its name, or ``None``.

    ``None`` reads the environment variable ``WGRASTER_DEVICE`` and otherwise takes a GPU
    when there is one, lavapipe when not.
    """
    want = (device or os.environ.get("WGRASTER_DEVICE") or "").strip().lower()
    ensure_runtime_dir()   # before the drivers load
    try:
        adapters = [
            a for a in wgpu.gpu.enumerate_adapters_sync()
            if a.info.get("backend_type") == "Vulkan"
            and all(f in a.features for f in REQUIRED_FEATURES)
        ]
    except Exception as exc:  # wgpu-native raises plain errors when no loader exists
        raise NoAdapterError(f"{INSTALL_HINT}\n(wgpu said: {exc})") from None
    if not adapters:
        raise NoAdapterError(INSTALL_HINT)
    if want:
        chosen = [a for a in adapters if _matches(a, want)]
        if not chosen:
            names = ", ".join(a.info.get("device", "?") for a in adapters)
            raise NoAdapterError(f"no Vulkan adapter matches {want!r}; available: {names}")
        return chosen[0]
    gpus = [a for a in adapters if _matches(a, "gpu")]
    return (gpus or adapters)[0]


def open_device(
    adapter: wgpu.GPUAdapter, vis64: bool | None = None
) -> tuple[wgpu.GPUDevice, DeviceInfo]:
    """Create a device with the features and limits the passes need.

    ``vis64=None`` uses 64-bit atomics when the adapter has them; ``False`` forces the
    32-bit two-phase path (tests compare the two).
    """
    info = adapter.info
    has64 = INT64_ATOMICS in adapter.features
    if vis64 is None:
        vis64 = has64
    elif vis64 and not has64:
        raise NoAdapterError(f"this adapter has no {INT64_ATOMICS} feature")
    features = list(REQUIRED_FEATURES)
    if vis64:
        features.append(INT64_ATOMICS)
    timestamps = TIMESTAMPS in adapter.features
    if timestamps:
        features.append(TIMESTAMPS)
    # On a CPU adapter every buffer is host memory, so mapping the outputs themselves saves
    # the copy through a staging buffer; on a GPU such buffers would live in slow memory.
    direct_reads = info.get("adapter_type") == "CPU" and MAPPABLE in adapter.features
    if direct_reads:
        features.append(MAPPABLE)
    lim = adapter.limits
    limits = {
        "max-storage-buffer-binding-size": lim["max-storage-buffer-binding-size"],
        "max-buffer-size": lim["max-buffer-size"],
        "max-storage-buffers-per-shader-stage": min(32, lim["max-storage-buffers-per-shader-stage"]),
    }
    device = adapter.request_device_sync(
        label="wgraster", required_features=features, required_limits=limits
    )
    return device, DeviceInfo(
        name=info.get("device", "?"),
        adapter_type=info.get("adapter_type", "?"),
        backend=info.get("backend_type", "?"),
        driver=info.get("description", ""),
        features=frozenset(adapter.features),
        vis64=vis64,
        timestamps=timestamps,
        direct_reads=direct_reads,
    )
