"""WGSL sources: loading, a tiny ``#import`` / ``#ifdef`` preprocessor, and compiled pipelines.

Each pass is one file in ``wgsl/``; shared structs and helpers live in ``wgsl/shared/`` and
are pulled in with ``#import name``. ``#ifdef NAME`` / ``#ifndef NAME`` / ``#else`` /
``#endif`` select variants from a set of defines (for example ``VIS64``). A define of the form
``NAME=VALUE`` also sets the pipeline-overridable constant ``NAME`` (a WGSL ``override``
declaration the source keeps inside ``#ifdef NAME``) to VALUE when the pipeline is created.

A pass may also come from a ``ShaderSource`` of one's own (a file anywhere, or text), whose
``#import name`` looks in its own folder first and then in ``wgsl/shared/``; and any shared
module may be replaced by another source for one pass (``modules``). The preprocessor keeps
the file and line every output line came from, so a compile error names the line of the file
that holds it.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib.resources import files
from pathlib import Path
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
_WORKGROUP = re.compile(r"@workgroup_size\s*\(([^)]*)\)\s*(?:@\w+(?:\([^)]*\))?\s*)*fn\s+main\b")
_NAGA_SPAN = re.compile(r"wgsl:(\d+):(\d+)")
CONTEXT_LINES = 3           # lines of preprocessed source shown on each side of a compile error


@dataclass(frozen=True)
class BindingDecl:
    """Where a pass declares one of its buffers: bind group, binding slot and buffer type
    (``uniform``, ``read-only-storage`` or ``storage``)."""

    group: int
    binding: int
    kind: str


class ShaderError(RuntimeError):
    """A shader file is missing or its preprocessor directives do not balance."""


class ShaderCompileError(ShaderError):
    """The device refused a preprocessed shader. ``file`` and ``line`` locate the error in
    the file that holds it (through the ``#import`` expansion), ``source`` is the
    preprocessed WGSL that was compiled."""

    def __init__(self, message: str, file: str | None, line: int | None, source: str):
        super().__init__(message)
        self.file = file
        self.line = line
        self.source = source


@dataclass(frozen=True)
class ShaderSource:
    """The WGSL of a pass or a shared module that is not one of the package's files:
    ``text``, ``origin`` (its path, or a name in angle brackets, for messages) and the
    ``directory`` its own ``#import`` lines look in before ``wgsl/shared/``. Make one with
    ``ShaderSource.load`` (a path, or WGSL text)."""

    text: str
    origin: str
    directory: str | None = field(default=None)

    @classmethod
    def load(cls, wgsl: str | os.PathLike, name: str = "<source>") -> ShaderSource:
        """``wgsl`` as a source: a path (``os.PathLike``, or a string ending in ``.wgsl``)
        is read now; any other string is WGSL text, called ``name`` in messages."""
        if isinstance(wgsl, ShaderSource):
            return wgsl
        if isinstance(wgsl, os.PathLike) or (isinstance(wgsl, str) and wgsl.endswith(".wgsl")
                                            and "\n" not in wgsl):
            path = Path(wgsl)
            try:
                text = path.read_text()
            except OSError as exc:
                raise ShaderError(f"cannot read shader file {path}: {exc.strerror or exc}") from None
            return cls(text, str(path), str(path.resolve().parent))
        if not isinstance(wgsl, str):
            raise TypeError(f"a shader is a path or WGSL text, not {type(wgsl).__name__}")
        return cls(wgsl, name)


# Replacements of shared modules for one pass: (module name, source) pairs, sorted by name.
Modules = tuple[tuple[str, ShaderSource], ...]


@dataclass(frozen=True)
class Preprocessed:
    """A preprocessed pass: its WGSL ``code``, where each of its lines came from
    (``lines[i]`` = (file, line number) of code line i + 1) and the modules it imported."""

    code: str
    lines: tuple[tuple[str, int], ...]
    imports: frozenset[str]

    def origin(self, line: int) -> tuple[str, int] | None:
        """The (file, line) of code line ``line`` (1-based), None outside the code."""
        return self.lines[line - 1] if 1 <= line <= len(self.lines) else None

    def context(self, line: int, around: int = CONTEXT_LINES) -> str:
        """The code lines around ``line``, numbered, each with its file and line, ``>`` at ``line``."""
        code, rows = self.code.splitlines(), []
        for i in range(max(1, line - around), min(len(self.lines), line + around) + 1):
            file, n = self.lines[i - 1]
            rows.append(f"{'>' if i == line else ' '} {i:5d} | {code[i - 1]}    [{os.path.basename(file)}:{n}]")
        return "\n".join(rows)


def _read(path: Traversable) -> str:
    try:
        return path.read_text()
    except (FileNotFoundError, NotADirectoryError):
        raise ShaderError(f"shader file not found: {path}") from None


def preprocess(name: str, defines: frozenset[str] = frozenset(), root: Traversable = SHADER_DIR) -> str:
    """Return the WGSL source of pass ``name`` with imports inlined once and variants chosen."""
    return preprocess_pass(name, defines, root=root).code


def preprocess_source(text: str, defines: frozenset[str] = frozenset(), root: Traversable = SHADER_DIR,
                      origin: str = "<source>") -> str:
    """The same for WGSL source text (for example a custom pass that imports shared files)."""
    return _preprocess(text, origin, None, defines, {}, root).code


@cache
def preprocess_pass(name: str, defines: frozenset[str] = frozenset(), source: ShaderSource | None = None,
                    modules: Modules = (), root: Traversable = SHADER_DIR) -> Preprocessed:
    """Pass ``name`` preprocessed under ``defines``: the package's ``wgsl/name.wgsl``, or
    ``source`` when given; shared modules named in ``modules`` come from their sources."""
    if source is None:
        return _preprocess(_read(root / f"{name}.wgsl"), f"{name}.wgsl", None, defines, dict(modules), root)
    return _preprocess(source.text, source.origin, source.directory, defines, dict(modules), root)


def _preprocess(text: str, origin: str, directory: str | None, defines: frozenset[str],
                modules: Mapping[str, ShaderSource], root: Traversable) -> Preprocessed:
    out: list[str] = []
    lines: list[tuple[str, int]] = []
    seen: set[str] = set()
    _include(text, origin, directory, {d.partition("=")[0] for d in defines}, root, modules, seen, out, lines)
    return Preprocessed("\n".join(out) + "\n", tuple(lines), frozenset(seen))


def _module(name: str, directory: str | None, modules: Mapping[str, ShaderSource],
            root: Traversable) -> tuple[str, str, str | None]:
    """The text, origin and import folder of module ``name``: a replacement, else a file of
    the importing source's own folder, else the package's ``shared/name.wgsl``."""
    if name in modules:
        m = modules[name]
        return m.text, m.origin, m.directory
    if directory is not None:
        local = Path(directory) / f"{name}.wgsl"
        if local.is_file():
            return local.read_text(), str(local), directory
    shared = root / "shared" / f"{name}.wgsl"
    return _read(shared), str(shared), None


def _include(source: str, path: str, directory: str | None, names: set[str], root: Traversable,
             modules: Mapping[str, ShaderSource], seen: set[str], out: list[str],
             lines: list[tuple[str, int]]) -> None:
    """Append the lines of ``source`` that ``names`` keep to ``out`` (and their origins to
    ``lines``), each import not in ``seen`` inlined once. (A module-level function: a nested
    recursive one refers to itself, so every preprocessed pass would leave a reference cycle
    holding its whole source for the garbage collector.)"""
    active: list[bool] = []  # one entry per open #if: whether its branch is kept
    for lineno, line in enumerate(source.splitlines(), 1):
        m = _DIRECTIVE.match(line)
        keep = all(active)
        if m is None:
            if keep:
                out.append(line)
                lines.append((path, lineno))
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
            try:
                text, origin, folder = _module(arg, directory, modules, root)
            except ShaderError:
                raise ShaderError(f"{path}:{lineno}: #import {arg}: no module {arg}.wgsl"
                                  + (f" in {directory} or" if directory else " in")
                                  + " wgraster's wgsl/shared/") from None
            _include(text, origin, folder, names, root, modules, seen, out, lines)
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
def shader_bindings(name: str, defines: frozenset[str] = frozenset(), source: ShaderSource | None = None,
                    modules: Modules = (), root: Traversable = SHADER_DIR) -> dict[str, BindingDecl]:
    """The buffers pass ``name`` (from ``source`` and ``modules`` when given) declares
    under ``defines``, by WGSL variable name (what a plan's dispatch binds)."""
    return bindings(preprocess_pass(name, defines, source, modules, root).code,
                    source.origin if source is not None else f"{name}.wgsl")


def pass_bindings(name: str, defines: frozenset[str] = frozenset(),
                  root: Traversable = SHADER_DIR) -> dict[str, BindingDecl]:
    """The buffers the package's pass ``name`` declares under ``defines``, by variable name."""
    return shader_bindings(name, defines, None, (), root)


@cache
def workgroup_size(code: str, origin: str = "<source>") -> tuple[int, int, int]:
    """The ``@workgroup_size`` of entry point ``main`` in preprocessed ``code``: integer
    literals, or names of ``const`` integers declared in the code."""
    m = _WORKGROUP.search(code)
    if m is None:
        raise ShaderError(f"{origin}: no `@compute @workgroup_size(...) fn main` entry point")
    sizes = []
    for arg in (a.strip() for a in m.group(1).split(",") if a.strip()):
        lit = re.fullmatch(r"(\d+)[ui]?", arg)
        if lit is None:
            const = re.search(rf"\bconst\s+{re.escape(arg)}\s*(?::\s*\w+\s*)?=\s*(\d+)[ui]?\s*;", code)
            if const is None:
                raise ShaderError(f"{origin}: workgroup size {arg!r} is neither an integer nor a const integer; "
                                  "give the pass an explicit grid")
            lit = const
        sizes.append(int(lit.group(1)))
    sizes += [1] * (3 - len(sizes))
    return sizes[0], sizes[1], sizes[2]


def override_constants(defines: frozenset[str]) -> dict[str, float]:
    """The pipeline-overridable constants that ``NAME=VALUE`` defines set."""
    return {name: float(value) for name, _, value in (d.partition("=") for d in defines) if value}


def compile_error(pre: Preprocessed, label: str, exc: Exception) -> ShaderCompileError:
    """The device's refusal of ``pre`` as an error that names the file and line holding the
    fault (mapped back through the imports) and shows the preprocessed source around it."""
    text = str(exc)
    found = re.search(r"Shader '[^']*' (.*)", text)
    what = found.group(1).strip() if found else " ".join(t.strip() for t in text.splitlines() if t.strip())
    span = _NAGA_SPAN.search(text)
    if span is None:
        return ShaderCompileError(f"shader {label}: {what}", None, None, pre.code)
    line, col = int(span.group(1)), int(span.group(2))
    file, n = pre.origin(line) or ("<preprocessed>", line)
    return ShaderCompileError(f"{file}:{n}:{col}: shader {label}: {what}\n"
                              f"preprocessed source, line {line}:\n{pre.context(line)}", file, n, pre.code)


class PipelineCache:
    """Compiled compute pipelines of one device, keyed by (pass name, defines, source,
    module replacements)."""

    def __init__(self, device: wgpu.GPUDevice, root: Traversable = SHADER_DIR):
        self.device = device
        self.root = root
        self._pipelines: dict[tuple, wgpu.GPUComputePipeline] = {}
        self.compiled = 0  # number of pipelines compiled so far (tests check reuse)

    def get(self, name: str, defines: frozenset[str], source: ShaderSource | None = None,
            modules: Modules = ()) -> wgpu.GPUComputePipeline:
        """The pipeline of pass ``name`` under ``defines`` (compiled on first use). A shader
        the device refuses raises ShaderCompileError."""
        key = (name, defines, source, modules)
        pipeline = self._pipelines.get(key)
        if pipeline is None:
            pre = preprocess_pass(name, defines, source, modules, self.root)
            try:
                module = self.device.create_shader_module(label=name, code=pre.code)
                pipeline = self.device.create_compute_pipeline(
                    label=name, layout=self._layout(pre.code),
                    compute={"module": module, "entry_point": "main", "constants": override_constants(defines)})
            except wgpu.GPUError as exc:
                raise compile_error(pre, name, exc) from None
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
