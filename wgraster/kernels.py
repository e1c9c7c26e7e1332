"""Compute kernels of one's own in the frame plan.

- ``Pass``: a WGSL compute pass added to the plan (after or before a built-in or custom pass),
  binding buffers by variable name and dispatched over pixels, tiles, triangles, vertices
  or a fixed grid, with buffers of its own (``Buffer``).
- Shader variants: a built-in pass (``raster_tile``) or shared module (``lighting``) compiled
  from another file of the same interface (``shader_variants``, ``apply_variants``).
- ``Comparison``: two frames of the same scene (say built-in and variant) and where they differ.

``insert_passes`` and ``apply_variants`` transform a plan (``plan.build_plan``); the Renderer
applies them to every frame (``add_pass``, ``replace_shader``, ``render(read=...)``,
``compare``). Everything is checked before any work is submitted: a variable the shader
declares that names no buffer of the frame is a ``PlanError``; a shader the device refuses is
a ``ShaderCompileError`` naming the file and line.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import cache

import numpy as np
import wgpu

from .config import MAX_GROUPS, FrameConfig
from .frame import Frame
from .layouts import CHUNK_STRIDE, FRAME_RAYS_OFFSET, VIEW_RAYS_BYTES
from .plan import SHADOW_LABEL, Bind, Clear, Dispatch, PlanError, Step
from .resources import BUFFERS, STAGING, STORAGE, TIMESTAMPS, UNIFORM, BufferPool, BufferSpec
from .shaders import (
    SHADER_DIR,
    Modules,
    ShaderError,
    ShaderSource,
    preprocess_pass,
    shader_bindings,
    workgroup_size,
)

GRIDS = ("pixels", "tiles", "triangles", "vertices")       # also the counts of a Buffer
# The built-in passes in plan order (shadow views' raster passes prefixed SHADOW_LABEL):
# where a pass anchored to one that a frame leaves out goes.
RASTER_PASSES = ("cull_clusters", "setup", "clip", "bin_count", "bin_scan", "bin_scatter", "raster_tile")
LAYER_PASSES = (*RASTER_PASSES[:-1], "raster_layers")     # the chunks' passes for mask and blend materials
PASS_ORDER = ("tessellate", "transform", *(SHADOW_LABEL + p for p in RASTER_PASSES),
              *(SHADOW_LABEL + "mask " + p for p in LAYER_PASSES), "light_vertices",
              *RASTER_PASSES, "background", "shade", "resolve", *("layers " + p for p in LAYER_PASSES), "composite")
# Variables bound to part of a buffer without naming it.
ALIASES = {"rays": Bind("frame", FRAME_RAYS_OFFSET, VIEW_RAYS_BYTES)}
# Why a buffer of BUFFERS can be missing from a frame.
_ABSENT = {"out_linear": "request the color_linear output", "out_depth": "request the depth output",
           "out_normal": "request the normal output", "out_ids": "request triangle_id or instance_id",
           "vertex_color": "only frames with Gouraud materials have it",
           "shadow_maps": "only frames with shadowed lights have it",
           "shadow_frames": "only frames with shadowed lights have it",
           "shadow_views": "only frames with shadowed lights have it",
           "out_coverage": "request the coverage output",
           **dict.fromkeys(("edge_pixels", "sample_positions"), "only frames with samples > 1 have it")}
CUSTOM_USAGE = STORAGE | UNIFORM        # a pass's own buffer may be bound as either


def _count(count: int | str | Callable[[FrameConfig], int], config: FrameConfig) -> int:
    if callable(count):
        return int(count(config))
    if count == "pixels":
        return config.pixels
    if count == "tiles":
        tx, ty = config.tiles
        return tx * ty
    if count == "triangles":
        return config.num_triangles
    if count == "vertices":
        return config.num_vertices
    return int(count)


@dataclass(frozen=True, eq=False)
class Buffer:
    """A buffer of a custom pass's own: ``count`` elements of ``dtype`` (any numpy dtype,
    a structured one for an array of structs), where ``count`` is a number, ``"pixels"``
    (one element per pixel: read back as ``(height, width)``), ``"tiles"``, ``"triangles"``,
    ``"vertices"`` or a function of the frame's ``FrameConfig``. With ``data`` (an array of
    that dtype) the buffer holds ``data``, written every frame (parameters, a lookup
    table); otherwise it is zero-filled before its pass in every frame. It may be bound as
    storage or as a uniform, and read back like wgraster's own (``render(read=[name])``)."""

    dtype: np.dtype | type | str = np.uint32
    count: int | str | Callable[[FrameConfig], int] = "pixels"
    data: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "dtype", np.dtype(self.dtype))
        if self.data is not None:
            data = np.ascontiguousarray(self.data, dtype=self.dtype).reshape(-1)
            object.__setattr__(self, "data", data)
            object.__setattr__(self, "count", len(data))
        elif isinstance(self.count, str) and self.count not in GRIDS:
            raise ValueError(f"Buffer count {self.count!r}: give a number, a function of the frame "
                             f"config, or one of {GRIDS}")
        elif not (callable(self.count) or isinstance(self.count, str)) and int(self.count) < 0:
            raise ValueError(f"Buffer count must be >= 0, got {self.count}")

    def spec(self) -> BufferSpec:
        """Its spec in the buffer pool."""
        return BufferSpec(CUSTOM_USAGE, None if self.data is not None else self._nbytes, dtype=self.dtype,
                          per_pixel=self.count == "pixels")

    def _nbytes(self, config: FrameConfig) -> int:
        return _count(self.count, config) * self.dtype.itemsize


@dataclass(frozen=True, eq=False)
class Pass:
    """A compute pass of one's own in the frame plan.

    ``name``: its name in ``frame.timings`` (and an anchor for other passes).
    ``wgsl``: a path to a WGSL file, or WGSL text; ``#import name`` looks in the file's own
    folder, then in wgraster's ``wgsl/shared/`` (``types``, ``dispatch``, ``color``, ...).
    The entry point is ``fn main``.
    ``after`` / ``before``: the pass (built-in, like ``"shade"`` or ``"raster_tile"``, or
    custom) after whose last dispatch, or before whose first, it runs; neither: last.
    ``grid``: ``"pixels"`` (one invocation per pixel: ``global_invocation_id.xy`` is the
    pixel, row 0 at the top; invocations past the image must return), ``"tiles"`` (one per
    16 x 16 tile), ``"triangles"`` (one dispatch per chunk of triangles, invocations
    numbered as ``workgroup_index(wid, nwg) * threads + local_invocation_index``; a variable
    bound to ``chunk`` gets the chunk's ``Chunk`` (start, count)), ``"vertices"`` (numbered
    the same way, ``frame.num_vertices`` of them), a fixed ``(x, y, z)`` of workgroups, or a
    function of the ``FrameConfig`` giving one.
    ``binds``: WGSL variable -> buffer name (or ``plan.Bind``); a variable not listed binds the
    buffer of its own name: any of ``resources.BUFFERS`` in the frame, ``rays`` (the camera's
    ``ViewRays``), this pass's ``buffers`` or an earlier custom pass's.
    ``buffers``: name -> ``Buffer`` of its own.
    ``defines``: ``#ifdef`` names and ``NAME=VALUE`` pipeline constants."""

    name: str
    wgsl: ShaderSource | str | os.PathLike
    after: str | None = None
    before: str | None = None
    grid: str | tuple[int, int, int] | Callable[[FrameConfig], tuple[int, int, int]] = "pixels"
    binds: Mapping[str, str | Bind] = field(default_factory=dict)
    buffers: Mapping[str, Buffer] = field(default_factory=dict)
    defines: frozenset[str] | Iterable[str] = frozenset()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z_]\w*", self.name):
            raise ValueError(f"Pass name must be a word (letters, digits, _), got {self.name!r}")
        if self.name in PASS_ORDER:
            raise ValueError(f"Pass name {self.name!r} is a built-in pass; to replace it use "
                             "Renderer.replace_shader")
        if self.after is not None and self.before is not None:
            raise ValueError(f"pass {self.name}: give after= or before=, not both")
        if isinstance(self.grid, (list, tuple)):
            if len(self.grid) != 3 or not all(isinstance(g, (int, np.integer)) and 0 <= g <= MAX_GROUPS
                                              for g in self.grid):
                raise ValueError(f"pass {self.name}: grid {self.grid} must be 3 workgroup counts in 0..{MAX_GROUPS}")
            object.__setattr__(self, "grid", tuple(int(g) for g in self.grid))
        elif not callable(self.grid) and self.grid not in GRIDS:
            raise ValueError(f"pass {self.name}: grid {self.grid!r} is not one of {GRIDS}, (x, y, z) or a function")
        bad = [v for v, b in dict(self.binds).items() if not isinstance(b, (str, Bind))]
        if bad:
            raise TypeError(f"pass {self.name}: binds[{bad[0]!r}] must be a buffer name or a wgraster.plan.Bind")
        for b, buf in self.buffers.items():
            if not isinstance(buf, Buffer):
                raise TypeError(f"pass {self.name}: buffers[{b!r}] must be a wgraster.Buffer")
            if b in BUFFERS or b in ALIASES:
                raise ValueError(f"pass {self.name}: buffer name {b!r} is one of wgraster's own; choose another")
        object.__setattr__(self, "wgsl", ShaderSource.load(self.wgsl, f"<{self.name}>"))
        object.__setattr__(self, "defines", frozenset(self.defines))
        object.__setattr__(self, "binds", dict(self.binds))
        object.__setattr__(self, "buffers", dict(self.buffers))


def prepare_buffers(pool: BufferPool, config: FrameConfig, passes: Iterable[Pass]) -> None:
    """Make the custom passes' buffers for this frame (writing the ``data`` of those that
    have it)."""
    for p in passes:
        for name, buf in p.buffers.items():
            pool.declare(name, buf.spec())
            if buf.data is not None:
                pool.upload(name, buf.data)
            else:
                pool.ensure(name, max(1, buf.spec().size(config)))


def release_buffers(pool: BufferPool, p: Pass) -> None:
    """Release the buffers of pass ``p``."""
    for name in p.buffers:
        pool.undeclare(name)


def _linear(n: int, threads: int) -> tuple[int, int, int]:
    groups = -(-n // threads)
    return (groups, 1, 1) if groups <= MAX_GROUPS else (MAX_GROUPS, -(-groups // MAX_GROUPS), 1)


def _grids(p: Pass, code: str, config: FrameConfig) -> list[tuple[tuple[int, int, int], int | None]]:
    """The pass's dispatches: (grid, chunk index or None)."""
    if callable(p.grid):
        grid = tuple(int(g) for g in p.grid(config))
        if len(grid) != 3 or not all(0 <= g <= MAX_GROUPS for g in grid):
            raise PlanError(f"pass {p.name}: its grid function gave {grid}, not 3 workgroup counts in 0..{MAX_GROUPS}")
        return [(grid, None)]
    if isinstance(p.grid, tuple):
        return [(p.grid, None)]
    wx, wy, wz = workgroup_size(code, p.wgsl.origin)
    if p.grid == "pixels":
        return [((-(-config.width // wx), -(-config.height // wy), 1), None)]
    if p.grid == "tiles":
        tx, ty = config.tiles
        return [((-(-tx // wx), -(-ty // wy), 1), None)]
    if p.grid == "vertices":
        return [(_linear(config.num_vertices, wx * wy * wz), None)]
    return [(_linear(count, wx * wy * wz), i) for i, (_, count) in enumerate(config.chunks)]


def _resolve(p: Pass, variable: str, kind: str, config: FrameConfig, own: Mapping[str, Buffer]) -> Bind:
    """The buffer pass ``p`` binds to ``variable``, checked against the frame's buffers."""
    target = p.binds.get(variable, variable)
    bind = target if isinstance(target, Bind) else ALIASES.get(target, Bind(target))
    name = bind.buffer
    if name in own:
        return bind
    spec = BUFFERS.get(name)
    if spec is None or spec.usage in (STAGING, TIMESTAMPS):
        known = sorted([n for n, s in BUFFERS.items() if s.usage not in (STAGING, TIMESTAMPS)
                        and (s.when is None or s.when(config))] + list(ALIASES) + list(own))
        raise PlanError(f"pass {p.name} ({p.wgsl.origin}): variable {variable!r} binds buffer {name!r}, which "
                        f"this frame does not know; bind it with binds={{{variable!r}: ...}} to one of {known}")
    if spec.when is not None and not spec.when(config):
        raise PlanError(f"pass {p.name} ({p.wgsl.origin}): variable {variable!r} binds buffer {name!r}, which "
                        f"this frame does not have ({_ABSENT.get(name, 'this frame does not use it')})")
    needs = wgpu.BufferUsage.UNIFORM if kind == "uniform" else wgpu.BufferUsage.STORAGE
    if not spec.usage & needs:
        raise PlanError(f"pass {p.name} ({p.wgsl.origin}): variable {variable!r} is declared as "
                        f"var<{'uniform' if kind == 'uniform' else 'storage'}> but buffer {name!r} is "
                        f"{'a storage buffer' if kind == 'uniform' else 'a uniform buffer'}")
    return bind


def _position(steps: list[Step], p: Pass, custom: Mapping[str, tuple[Pass, list[Step]]]) -> int:
    """Where pass ``p`` goes in ``steps``, which hold the custom passes ``custom`` so far
    (name -> the pass and the steps it added)."""
    anchor = p.after if p.after is not None else p.before
    if anchor is None:
        return len(steps)
    if anchor in custom:
        anchor_pass, added = custom[anchor]
        at = [i for i, s in enumerate(steps) if any(s is a for a in added)]
        if not at:      # it has no steps in this frame (no triangles, say): its place
            return _position(steps, anchor_pass, custom)
        return at[-1] + 1 if p.after is not None else at[0]
    names = [s.timing_name if isinstance(s, Dispatch) else None for s in steps]
    if anchor in names:
        if p.after is not None:
            return len(names) - names[::-1].index(anchor)
        return names.index(anchor)
    if anchor not in PASS_ORDER:
        raise PlanError(f"pass {p.name}: no pass {anchor!r} to go {'after' if p.after else 'before'}; passes "
                        f"are {list(PASS_ORDER)} and the custom ones added before it ({list(custom)})")
    # an anchor this frame leaves out: where it would be, after the passes before it
    earlier = set(PASS_ORDER[:PASS_ORDER.index(anchor)])
    last = max((i for i, n in enumerate(names) if n in earlier), default=None)
    if last is not None:
        return last + 1
    return next(i for i, s in enumerate(steps) if isinstance(s, Dispatch)) if any(names) else len(steps)


def insert_passes(steps: list[Step], config: FrameConfig, passes: Iterable[Pass],
                  variants: Mapping[str, ShaderSource] | None = None) -> list[Step]:
    """``steps`` with each custom pass's dispatches inserted where it asks, in order, each
    preceded by the clears of its zero-filled buffers; imported modules replaced as
    ``variants`` says. Raises PlanError, before anything runs, for a variable that names no
    buffer of this frame or an anchor that does not exist."""
    steps = list(steps)
    variants = variants or {}
    custom: dict[str, tuple[Pass, list[Step]]] = {}
    own: dict[str, Buffer] = {}
    for p in passes:
        if p.name in custom:
            raise PlanError(f"two custom passes are called {p.name!r}")
        clash = sorted(own.keys() & p.buffers.keys())
        if clash:
            raise PlanError(f"pass {p.name}: buffers {clash} belong to an earlier pass")
        own.update(p.buffers)
        modules = _module_variants(p.name, p.defines, p.wgsl, variants)
        pre = preprocess_pass(p.name, p.defines, p.wgsl, modules)
        declared = shader_bindings(p.name, p.defines, p.wgsl, modules)
        unknown = sorted(p.binds.keys() - declared.keys())
        if unknown:
            raise PlanError(f"pass {p.name} ({p.wgsl.origin}): binds {unknown}, which the shader does not declare "
                            f"(it declares {sorted(declared)})")
        binds = {v: _resolve(p, v, d.kind, config, own) for v, d in declared.items()}
        new: list[Step] = [Clear(b) for b, buf in p.buffers.items() if buf.data is None]
        for grid, chunk in _grids(p, pre.code, config):
            b = {v: Bind("chunk", chunk * CHUNK_STRIDE, 16) if chunk is not None and bd == Bind("chunk") else bd
                 for v, bd in binds.items()}
            new.append(Dispatch(p.name, p.defines, tuple(sorted(b.items())), grid, None, p.name, p.wgsl, modules))
        at = _position(steps, p, custom)
        steps[at:at] = new
        custom[p.name] = (p, new)
    return steps


# -- shader variants ------------------------------------------------------------------------

@cache
def builtin_shaders() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The package's pass names and shared module names."""
    passes = sorted(f.name[:-5] for f in SHADER_DIR.iterdir() if f.name.endswith(".wgsl"))
    modules = sorted(f.name[:-5] for f in (SHADER_DIR / "shared").iterdir() if f.name.endswith(".wgsl"))
    return tuple(passes), tuple(modules)


def shader_variants(variants: Mapping[str, ShaderSource | str | os.PathLike | None]) -> dict[str, ShaderSource]:
    """``variants`` (a built-in pass or shared module name -> a WGSL path or text, None for
    the built-in one) checked and loaded."""
    passes, modules = builtin_shaders()
    out = {}
    for name, wgsl in variants.items():
        if name not in passes and name not in modules:
            raise ValueError(f"no built-in pass or shared module {name!r} to replace: passes are {list(passes)}, "
                             f"shared modules {list(modules)}")
        if wgsl is not None:
            out[name] = ShaderSource.load(wgsl, f"<{name} variant>")
    return out


def _module_variants(name: str, defines: frozenset[str], source: ShaderSource | None,
                     variants: Mapping[str, ShaderSource]) -> Modules:
    """The module replacements among ``variants`` that this pass imports."""
    _, modules = builtin_shaders()
    wanted = {m: s for m, s in variants.items() if m in modules}
    if not wanted:
        return ()
    imports = preprocess_pass(name, defines, source).imports
    return tuple(sorted((m, s) for m, s in wanted.items() if m in imports))


def apply_variants(steps: list[Step], variants: Mapping[str, ShaderSource]) -> list[Step]:
    """``steps`` with every built-in dispatch of a replaced pass compiled from its variant
    and every pass that imports a replaced module compiled with it. Raises PlanError when a
    variant does not declare exactly the variables the built-in pass binds."""
    if not variants:
        return list(steps)
    out: list[Step] = []
    for s in steps:
        if isinstance(s, Dispatch):
            source = variants.get(s.name) if s.source is None else s.source
            modules = s.modules or _module_variants(s.name, s.defines, source, variants)
            if source is not s.source or modules != s.modules:
                try:
                    declared = shader_bindings(s.name, s.defines, source, modules)
                except ShaderError as exc:
                    raise PlanError(f"variant of pass {s.name}: {exc}") from None
                bound = {v for v, _ in s.binds}
                if declared.keys() != bound:
                    what = ", ".join(o for _, o in modules) if source is None else source.origin
                    raise PlanError(
                        f"pass {s.name} with {what} (defines {sorted(s.defines)}) must declare the built-in "
                        f"pass's bindings: it lacks {sorted(bound - declared.keys())} and adds "
                        f"{sorted(declared.keys() - bound)}")
                s = replace(s, source=source, modules=modules)
        out.append(s)
    return out


# -- comparing frames -----------------------------------------------------------------------

@dataclass(repr=False)
class Comparison:
    """Two frames of one scene and camera (``builtin``, ``variant``) and where they differ:
    ``differing`` maps each output both hold to the number of pixels whose values differ in
    any channel (NaN equal to NaN, +inf to +inf); ``mask`` is (H, W), True where any output
    differs."""

    builtin: Frame
    variant: Frame
    differing: dict[str, int]
    mask: np.ndarray

    @classmethod
    def of(cls, builtin: Frame, variant: Frame) -> Comparison:
        """The comparison of two frames of the same size."""
        if (builtin.camera.width, builtin.camera.height) != (variant.camera.width, variant.camera.height):
            raise ValueError("frames of different sizes cannot be compared pixel by pixel")
        mask = np.zeros((builtin.camera.height, builtin.camera.width), bool)
        differing = {}
        for name in builtin.outputs:
            a, b = getattr(builtin, name), getattr(variant, name)
            if b is None:
                continue
            same = (a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == "f" else a == b
            diff = ~same.all(axis=-1) if same.ndim == 3 else ~same
            differing[name] = int(diff.sum())
            mask |= diff
        return cls(builtin, variant, differing, mask)

    @property
    def identical(self) -> bool:
        """Whether every output compared holds the same values in both frames."""
        return not self.mask.any()

    def __repr__(self) -> str:
        diffs = ", ".join(f"{k}: {v}" for k, v in self.differing.items())
        return f"Comparison({'identical' if self.identical else f'{int(self.mask.sum())} pixels differ'}; {diffs})"
