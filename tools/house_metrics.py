#!/usr/bin/env python3
"""The house in numbers: package and bench line counts, the longest function and class,
and the import graph (modules, arrows between them), for a checkout.

    python3 tools/house_metrics.py [CHECKOUT]          (default: this repository)
"""
import ast
import os
import sys


def py_files(root):
    for dp, _, files in os.walk(root):
        if "__pycache__" not in dp:
            yield from (os.path.join(dp, f) for f in sorted(files) if f.endswith(".py"))


def lines(path):
    with open(path) as fh:
        return sum(1 for _ in fh)


def main(repo):
    pkg = os.path.join(repo, "sph_petsc")
    files = list(py_files(pkg))
    longest_f, longest_c, arrows, modules = (0, ""), (0, ""), set(), set()
    for path in files:
        rel = os.path.relpath(path, pkg)[:-3].replace(os.sep, ".")
        mod = rel[:-9] if rel.endswith(".__init__") else rel
        modules.add(mod)
        tree = ast.parse(open(path).read())
        pkg_parts = rel.split(".")[:-1]
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                longest_f = max(longest_f, (n, f"{mod}.{node.name} ({len(node.args.args)} parameters)"))
            elif isinstance(node, ast.ClassDef):
                longest_c = max(longest_c, (node.end_lineno - node.lineno + 1, f"{mod}.{node.name}"))
            elif isinstance(node, ast.ImportFrom) and node.level > 0:
                base = pkg_parts[:len(pkg_parts) - (node.level - 1)]
                if node.module:
                    arrows.add((mod, ".".join(base + node.module.split("."))))
                else:
                    for a in node.names:
                        cand = os.path.join(pkg, *base, a.name)
                        arrows.add((mod, ".".join(base + [a.name]) if os.path.exists(cand + ".py")
                                    or os.path.isdir(cand) else (".".join(base) or "__init__")))
    arrows = {(a, b) for a, b in arrows if a != b}
    bench = os.path.join(repo, "bench")
    print(f"package: {sum(map(lines, files))} lines in {len(files)} files "
          f"({len([f for f in files if not f.endswith('__init__.py')])} modules besides __init__)")
    print(f"longest function: {longest_f[1]}, {longest_f[0]} lines")
    print(f"longest class: {longest_c[1]}, {longest_c[0]} lines")
    print(f"import graph: {len(modules)} modules, {len(arrows)} arrows")
    print(f"bench/: {sum(map(lines, py_files(bench)))} lines in {len(list(py_files(bench)))} files")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
