"""Shape of the package: lines per module, the longest functions, the import graph and its cycles.

Usage: python benchmarks/code_shape.py [SRC_DIR] [--top N]

Prints numbers only (a before/after figure for a restructuring): every module with its
line count, the N longest functions (lines from ``def`` to the last line of the body),
the package-internal import graph (module-level imports, and separately the imports
inside functions) and every cycle of the module-level graph.
"""

from __future__ import annotations

import argparse
import ast
import os
import sys


def modules(src: str) -> dict:
    """``{dotted module name: path}`` of every ``.py`` file under ``src`` (the folder holding the package)."""
    out = {}
    for root, _, files in os.walk(src):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(root, f)
                rel = os.path.relpath(path, src)[:-3].replace(os.sep, ".")
                out[rel[:-9] if rel.endswith(".__init__") else rel] = path
    return out


def _resolve(name: str, node: ast.ImportFrom, is_pkg: bool) -> str:
    if not node.level:
        return node.module or ""
    parts = name.split(".")
    base = parts if is_pkg else parts[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(name: str, path: str, known: dict) -> tuple:
    """``(module-level, in-function)`` sets of package modules that ``name`` imports."""
    tree = ast.parse(open(path, encoding="utf-8").read())
    top, lazy = set(), set()
    is_pkg = path.endswith("__init__.py")

    def add(target, into):
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != name and not name.startswith(target + "."):  # ancestors load first anyway
            into.add(target)

    def visit(node, into):
        for child in ast.iter_child_nodes(node):
            here = lazy if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else into
            if isinstance(child, ast.Import):
                for a in child.names:
                    add(a.name, here)
            elif isinstance(child, ast.ImportFrom):
                mod = _resolve(name, child, is_pkg)
                for a in child.names:
                    add(f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod, here)
            visit(child, here)

    visit(tree, top)
    return top, lazy - top


def functions(path: str) -> list:
    """``[(lines, qualified name)]`` of every function in the file."""
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    out = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out.append((child.end_lineno - child.lineno + 1, prefix + child.name))
                visit(child, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")

    visit(tree, "")
    return out


def cycles(graph: dict) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def main(argv=None) -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", nargs="?", default=os.path.join(os.path.dirname(here), "src"))
    ap.add_argument("--top", type=int, default=15)
    args = ap.parse_args(argv)
    mods = modules(args.src)
    lines = {m: sum(1 for _ in open(p, encoding="utf-8")) for m, p in mods.items()}
    total = sum(lines.values())
    print(f"modules: {len(mods)}, lines: {total}")
    for m in sorted(mods, key=lambda m: -lines[m]):
        print(f"  {lines[m]:6d}  {100 * lines[m] / total:5.1f} %  {m}")
    funcs = sorted(((n, f"{m}:{f}") for m, p in mods.items() for n, f in functions(p)), reverse=True)
    n_annot = 0
    for p in mods.values():
        tree = ast.parse(open(p, encoding="utf-8").read())
        n_annot += sum(
            1
            for x in ast.walk(tree)
            if isinstance(x, (ast.FunctionDef, ast.AsyncFunctionDef)) and x.returns is not None
        )
    print(
        f"functions: {len(funcs)}, with a return annotation: {n_annot}, over 60 lines: "
        f"{sum(1 for n, _ in funcs if n > 60)}"
    )
    for n, f in funcs[: args.top]:
        print(f"  {n:5d}  {f}")
    graph, lazy_graph = {}, {}
    for m, p in mods.items():
        graph[m], lazy_graph[m] = imports(m, p, mods)
    print("import graph (module level; [lazy: imports inside functions]):")
    for m in sorted(graph):
        if graph[m] or lazy_graph[m]:
            lazy = f"  [lazy: {', '.join(sorted(lazy_graph[m]))}]" if lazy_graph[m] else ""
            print(f"  {m} -> {', '.join(sorted(graph[m]))}{lazy}")
    both = {m: graph[m] | lazy_graph[m] for m in graph}
    for title, g in (("cycles (module level)", graph), ("cycles (with lazy imports)", both)):
        found = [c for c in cycles(g) if not all(x == c[0].split(".")[0] for x in c)]
        print(f"{title}: {len(found)}")
        for c in found:
            print("  " + " <-> ".join(c))
    return 0


if __name__ == "__main__":
    sys.exit(main())
