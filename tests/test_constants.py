"""Host-side copies of shader constants (module-level constants anywhere in the wgraster
package, and the name tuples whose indices the shaders read as WRAP_*, FILTER_*, SHADING_*)
agree with the WGSL sources: every name defined on both sides, integer or float."""

from __future__ import annotations

import ast
import importlib
import operator
import pkgutil
import re

import numpy as np
import pytest

import wgraster
from wgraster.shaders import SHADER_DIR

# host tuples of names whose index is a WGSL constant: WRAPS.index("clamp") == WRAP_CLAMP
ENUMERATIONS = {"WRAPS": "WRAP", "FILTERS": "FILTER", "SHADING_MODES": "SHADING"}
# WGSL families the host reads or writes by index: each member needs a host copy
MIRRORED_PREFIXES = ("STATUS_", "FAIL_", "LIGHT_", "DISPATCH_", "GRID_", "WRAP_", "FILTER_", "SHADING_")
# single constants that have a host copy (so that a rename on one side is noticed)
MIRRORED_NAMES = ("TILE", "CLUSTER", "BLOCK_W", "BLOCK_H", "NO_CONE", "NO_BOUNDS", "MAX_LIGHTS", "MAX_SAMPLES")

_CONST = re.compile(r"^const (\w+)\s*(?::\s*(\w+))?\s*=\s*([^;]+);", re.M)
_LITERAL = re.compile(r"\b(0[xX][0-9a-fA-F]+|[0-9]+\.?[0-9]*(?:[eE][+-]?[0-9]+)?)[uifh]?\b")
_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Mod: operator.mod, ast.LShift: operator.lshift, ast.RShift: operator.rshift,
        ast.BitOr: operator.or_, ast.BitAnd: operator.and_}
_SCALARS = {"u32": int, "i32": int, "f32": float, None: None}


def _evaluate(expr: str, kind: type | None, lookup) -> int | float | None:
    """A WGSL scalar const-expression of literals, other constants (``lookup(name)``) and
    arithmetic, or None when it uses anything else."""

    def ev(node):
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return node.value
        if isinstance(node, ast.Name) and (v := lookup(node.id)) is not None:
            return v
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            a, b = ev(node.left), ev(node.right)
            if isinstance(node.op, ast.Div) and kind is int:
                return int(a / b)            # WGSL integer division truncates
            return _OPS[type(node.op)](a, b)
        raise ValueError(ast.dump(node))

    try:
        value = ev(ast.parse(_LITERAL.sub(r"\1", expr.strip()), mode="eval").body)
    except (SyntaxError, ValueError, ZeroDivisionError):
        return None
    return kind(value) if kind is not None else value


def wgsl_definitions() -> dict[str, list[tuple[str, str | None, int | float | None]]]:
    """Every module-scope scalar ``const`` in the shaders: name -> [(file, type, value)],
    value None where the expression is not plain arithmetic."""
    raw: dict[str, list[tuple[str, str | None, str]]] = {}
    for path in sorted(SHADER_DIR.rglob("*.wgsl")):
        for name, typ, expr in _CONST.findall(path.read_text()):
            typ = typ or None
            if typ in _SCALARS:               # vectors, matrices: no host copies
                raw.setdefault(name, []).append((str(path.relative_to(SHADER_DIR)), typ, expr))
    resolving: set[str] = set()

    def lookup(name: str) -> int | float | None:   # a constant used in another's expression
        if name not in raw or name in resolving:
            return None
        resolving.add(name)
        _, typ, expr = raw[name][0]
        value = _evaluate(expr, _SCALARS[typ], lookup)
        resolving.discard(name)
        return value

    return {name: [(where, typ, _evaluate(expr, _SCALARS[typ], lookup)) for where, typ, expr in defs]
            for name, defs in raw.items()}


def host_definitions() -> dict[str, dict[str, int | float]]:
    """Module-level int and float constants of every wgraster module, and the indices of the
    name tuples in ENUMERATIONS: name -> {module: value}."""
    found: dict[str, dict[str, int | float]] = {}
    for info in pkgutil.walk_packages(wgraster.__path__, "wgraster."):
        if info.name.endswith(".__main__"):
            continue                          # importing it runs the command line
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if not re.fullmatch(r"[A-Z][A-Z0-9_]*", name):
                continue
            if type(value) in (int, float):
                found.setdefault(name, {})[info.name] = value
            elif name in ENUMERATIONS and isinstance(value, tuple):
                for i, member in enumerate(value):
                    found.setdefault(f"{ENUMERATIONS[name]}_{member.upper()}", {})[f"{info.name}.{name}"] = i
    return found


WGSL = wgsl_definitions()
HOST = host_definitions()
SHARED = sorted(set(WGSL) & set(HOST))


def test_wgsl_constants_are_defined_once():
    for name, defs in WGSL.items():
        assert len({(typ, value) for _, typ, value in defs}) == 1, f"{name} defined differently: {defs}"


def test_every_mirrored_constant_has_a_host_copy():
    want = {n for n in WGSL if n.startswith(MIRRORED_PREFIXES)} | set(MIRRORED_NAMES)
    assert want <= set(WGSL), f"not in the shaders: {sorted(want - set(WGSL))}"
    assert want <= set(SHARED), f"no host copy of {sorted(want - set(SHARED))}"


@pytest.mark.parametrize("name", SHARED)
def test_host_constant_matches_the_shaders(name):
    (where, typ, wgsl), *_ = WGSL[name]
    assert wgsl is not None, f"{name} in {where} is not a plain const-expression"
    hosts = HOST[name]
    assert len(set(hosts.values())) == 1, f"host copies of {name} disagree: {hosts}"
    host = next(iter(hosts.values()))
    if typ == "f32" or isinstance(wgsl, float):
        assert np.float32(host) == np.float32(wgsl), f"{name}: host {hosts}, {where}: {wgsl}"
    else:
        assert type(host) is int and host == wgsl, f"{name}: host {hosts}, {where}: {wgsl}"
        assert typ != "u32" or host >= 0


def test_valued_defines_select_variants_and_set_override_constants():
    """A ``NAME=VALUE`` define turns on ``#ifdef NAME`` and sets the pipeline constant NAME;
    plain defines set no constant."""
    from wgraster.shaders import override_constants, preprocess_source
    src = "#ifdef N\noverride N: u32;\n#else\nconst N: u32 = 9u;\n#endif\n#ifndef N\nnever\n#endif\n"
    assert preprocess_source(src, frozenset({"N=3", "FLAG"})) == "override N: u32;\n"
    assert preprocess_source(src) == "const N: u32 = 9u;\nnever\n"
    assert override_constants(frozenset({"N=3", "FLAG"})) == {"N": 3.0}
