"""The library's modules import each other without cycles, and it holds no benchmark code."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "wgraster"


def module_imports() -> dict[str, set[str]]:
    """wgraster module -> the wgraster modules it imports (at any depth of its code)."""
    graph: dict[str, set[str]] = {}
    for path in PACKAGE.glob("*.py"):
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    deps.add(node.module.split(".")[0])
                else:
                    deps.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("wgraster."):
                deps.add(node.module.split(".")[1])
        graph[path.stem] = deps - {path.stem}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}          # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> list[str] | None:
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return path[path.index(d):] + [d] if d in path else path + [d]
            if d not in state and (cycle := visit(d, path + [d])):
                return cycle
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m, [m])):
            return cycle
    return None


def test_no_import_cycle():
    graph = module_imports()
    assert {"renderer", "encode", "plan", "executor", "resources", "config", "layouts"} <= set(graph)
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"
    # the check itself finds a cycle
    assert find_cycle({**graph, "layouts": graph["layouts"] | {"renderer"}}) is not None


def test_the_package_holds_no_benchmark_code():
    sources = [p for p in PACKAGE.rglob("*") if p.suffix in (".py", ".wgsl")]
    offenders = [p.name for p in sources if "bench" in p.read_text().lower()]
    assert not offenders, offenders
