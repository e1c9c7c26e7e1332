"""WGSL sources: loading, a tiny ``#import`` / ``#ifdef`` preprocessor, and compiled pipelines.

Each pass is one file in ``wgsl/``; shared structs and helpers live in ``wgsl/shared/`` and
are pulled in with ``#import name``. ``#ifdef NAME`` / ``#ifndef NAME`` / ``#else`` /
``#endif`` select variants from a set of defines (for example ``VIS64``). A define of the form
``NAME=VALUE`` also sets the pipeline-overridable constant ``NAME`` (a WGSL ``override``
declaration the source keeps inside ``#ifdef NAME``) to VALUE when the pipeline is created.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import TYPE_CHECKING

import wgpu

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

# The shaders ship inside the package (wgraster/wgsl/, shared modules in wgsl/shared/).
SHADER_DIR: Traversable = files("wgraster") / "wgsl"

_DIRECTIVE = re.compile(r"^\s*#(import|ifdef|ifndef|else|endif)\b\s*(\w*)\s*$")
_BINDING = re.compile(
    r"@group\((\d+)\)\s*@binding\((\d+)\)\s*var<\s*(uniform|storage)\s*(?:,\s*(read_write|read))?\s*>\s*(\w+)\s*:")
_BUFFER_TYPE = {"uniform": "uniform", "read": "read-only-storage", "read_write": "storage"}


@dataclass(frozen=True)
class BindingDecl:
    """Where a pass declares one of its buffers: bind group, binding slot and buffer type
    (``uniform``, ``read-only-storage`` or ``storage``)."""

    group: int
    binding: int
    kind: str


class ShaderError(RuntimeError):
    """A shader file is missing or its preprocessor directives do not balance."""


def _read(path: Traversable) -> str:
    try:
        return path.read_text()
    except (FileNotFoundError, NotADirectoryError):
        raise ShaderError(f"shader file not found: {path}") from None


def preprocess(name: str, defines: frozenset[str] = frozenset(), root: Traversable = SHADER_DIR) -> str:
    """Return the WGSL source of pass ``name`` with imports inlined once and variants chosen."""
    return preprocess_source(_read(root / f"{name}.wgsl"), defines, root, origin=f"{name}.wgsl")


def preprocess_source(text: str, defines: frozenset[str] = frozenset(), root: Traversable = SHADER_DIR,
                      origin: str = "<source>") -> str:
    """The same for WGSL source text (for example a custom pass that imports shared files)."""
    out: list[str] = []
    _include(text, origin, {d.partition("=")[0] for d in defines}, root, set(), out)
    return "\n".join(out) + "\n"


def _include(source: str, path: str, names: set[str], root: Traversable, seen: set[str], out: list[str]) -> None:
    """Append the lines of ``source`` that ``names`` keep to ``out``, each import not in
    ``seen`` inlined once. (A module-level function: a nested recursive one refers to itself,
    so every preprocessed pass would leave a reference cycle holding its whole source for the
    garbage collector.)"""
    active: list[bool] = []  # one entry per open #if: whether its branch is kept
    for lineno, line in enumerate(source.splitlines(), 1):
        m = _DIRECTIVE.match(line)
        keep = all(active)
        if m is None:
            if keep:
                out.append(line)
            continue
        word, arg = m.groups()
        if word == "ifdef":
            active.append(arg in names)
        elif word == "ifndef":
            active.append(arg not in names)
        elif word == "else":
            if not active:
                raise ShaderError(f"{path}:{lineno}: #else without #ifdef")
            active[-1] = not active[-1]
        elif word == "endif":
            if not active:
                raise ShaderError(f"{path}:{lineno}: #endif without #ifdef")
            active.pop()
        elif keep and arg not in seen:  # import
            seen.add(arg)
            shared = root / "shared" / f"{arg}.wgsl"
            _include(_read(shared), str(shared), names, root, seen, out)
    if active:
        raise ShaderError(f"{path}: unterminated #ifdef")


def bindings(code: str, origin: str = "<source>") -> dict[str, BindingDecl]:
    """The buffers that preprocessed WGSL ``code`` declares, by variable name."""
    out: dict[str, BindingDecl] = {}
    slots: set[tuple[int, int]] = set()
    for g, b, space, access, name in _BINDING.findall(code):
        decl = BindingDecl(int(g), int(b), _BUFFER_TYPE["uniform" if space == "uniform" else (access or "read")])
        if name in out or (decl.group, decl.binding) in slots:
            raise ShaderError(f"{origin}: binding {name} (group {g}, binding {b}) is declared twice")
        out[name] = decl
        slots.add((decl.group, decl.binding))
    return out


@cache
def pass_bindings(name: str, defines: frozenset[str] = frozenset(),
                  root: Traversable = SHADER_DIR) -> dict[str, BindingDecl]:
    """The buffers pass ``name`` declares under ``defines``, by WGSL variable name (what a
    plan's dispatch binds)."""
    return bindings(preprocess(name, defines, root), f"{name}.wgsl")


def override_constants(defines: frozenset[str]) -> dict[str, float]:
    """The pipeline-overridable constants that ``NAME=VALUE`` defines set."""
    return {name: float(value) for name, _, value in (d.partition("=") for d in defines) if value}


class PipelineCache:
    """Compiled compute pipelines of one device, keyed by (pass name, defines)."""

    def __init__(self, device: wgpu.GPUDevice, root: Traversable = SHADER_DIR):
        self.device = device
        self.root = root
        self._pipelines: dict[tuple[str, frozenset[str]], wgpu.GPUComputePipeline] = {}
        self.compiled = 0  # number of pipelines compiled so far (tests check reuse)

    def get(self, name: str, defines: frozenset[str]) -> wgpu.GPUComputePipeline:
        key = (name, defines)
        pipeline = self._pipelines.get(key)
        if pipeline is None:
            code = preprocess(name, defines, self.root)
            module = self.device.create_shader_module(label=name, code=code)
            pipeline = self.device.create_compute_pipeline(
                label=name, layout=self._layout(code),
                compute={"module": module, "entry_point": "main", "constants": override_constants(defines)})
            self._pipelines[key] = pipeline
            self.compiled += 1
        return pipeline

    def close(self) -> None:
        """Drop every compiled pipeline (their GPU objects are released with them)."""
        self._pipelines.clear()

    def _layout(self, code: str) -> wgpu.GPUPipelineLayout:
        """An explicit layout from the declarations, so a variant that leaves a binding unused
        (say, an output that was not requested) keeps the same bind group shape."""
        groups: dict[int, list[dict]] = {}
        for decl in bindings(code).values():
            groups.setdefault(decl.group, []).append({
                "binding": decl.binding, "visibility": wgpu.ShaderStage.COMPUTE, "buffer": {"type": decl.kind}})
        layouts = [self.device.create_bind_group_layout(entries=groups.get(i, []))
                   for i in range(max(groups, default=-1) + 1)]
        return self.device.create_pipeline_layout(bind_group_layouts=layouts)
