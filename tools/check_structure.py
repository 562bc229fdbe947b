"""Structure checks of the package, from its source alone (``ast``; nothing is imported or run).

    python tools/check_structure.py            # all three checks; exit status 1 if any fails
    python tools/check_structure.py --cycles   # no import cycle between the package's modules
    python tools/check_structure.py --lazy     # no import inside a function in ernie_rws/studies/
    python tools/check_structure.py --long     # no function over MAX_LINES lines in ernie_rws/ (but ALLOWED)
    python tools/check_structure.py --root DIR # the same checks of another checkout

For cycles every import counts, also one inside a function (deferring an import hides a cycle, it
does not remove it); ``if TYPE_CHECKING:`` blocks are type hints, never run, and are left out.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if "--root" in sys.argv:  # another checkout (to compare): --root DIR
    ROOT = Path(sys.argv[sys.argv.index("--root") + 1]).resolve()
    del sys.argv[sys.argv.index("--root"):sys.argv.index("--root") + 2]
PACKAGE = ROOT / "ernie_rws"
LAZY_FREE = PACKAGE / "studies"  # the folder where no function may import
MAX_LINES = 60
# function -> why it may be longer (owned by another work package at the time of writing)
ALLOWED: dict[str, str] = {}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> list[str]:
    if node.level == 0:
        base = node.module or ""
    else:
        parts = module.split(".")
        keep = len(parts) - node.level + (1 if is_package else 0)
        base = ".".join(parts[:keep] + ([node.module] if node.module else []))
    names = [f"{base}.{a.name}" for a in node.names]
    # ``from . import sibling`` imports the sibling, not the package (which is initialised first anyway)
    return names if node.module is None else [base] + names


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """Every import statement of a module, those inside functions too (a cycle they hide is still a
    cycle), but not those under ``if TYPE_CHECKING:`` (type hints, never run)."""
    hidden = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and _is_type_checking(node)
              for stmt in node.body for n in ast.walk(stmt)}
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in hidden]


def import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports anywhere (a name imported from a package that is itself
    a module of it counts as that module)."""
    files = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        deps = set()
        for node in _imports(tree):
            targets = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                _resolve(name, path.name == "__init__.py", node)
            # a module's own packages are initialised before it: importing one is no edge
            deps |= {t for t in targets if t in files and t != name and not name.startswith(t + ".")}
        graph[name] = deps
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan), each a cycle or a knot of them."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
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

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def lazy_imports(folder: Path = LAZY_FREE) -> list[str]:
    """``file:line`` of every import inside a function below ``folder``."""
    found = []
    for path in sorted(folder.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                for node in ast.walk(fn):
                    if isinstance(node, (ast.Import, ast.ImportFrom)) or (
                            isinstance(node, ast.Call) and isinstance(node.func, (ast.Name, ast.Attribute))
                            and getattr(node.func, "id", getattr(node.func, "attr", "")) in ("import_module", "__import__")):
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return sorted(set(found))


def long_functions(max_lines: int = MAX_LINES) -> list[tuple[str, int]]:
    """``(file:Qualified.name, lines)`` of every function over ``max_lines`` lines (decorators to last line)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))

        def walk(node, prefix="", path=path):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    start = min([child.lineno] + [d.lineno for d in child.decorator_list])
                    n = child.end_lineno - start + 1
                    name = f"{prefix}{child.name}"
                    if n > max_lines:
                        found.append((f"{path.relative_to(PACKAGE)}:{name}", n))
                    walk(child, name + ".")
                elif isinstance(child, ast.ClassDef):
                    walk(child, f"{prefix}{child.name}.")

        walk(tree)
    return found


def main(argv: list[str]) -> int:
    which = set(argv) or {"--cycles", "--lazy", "--long"}
    ok = True
    if "--cycles" in which:
        graph = import_graph()
        cycles = find_cycles(graph)
        print(f"import cycles among {len(graph)} modules: {len(cycles)}")
        for c in cycles:
            print("  cycle:", " <-> ".join(c))
        ok &= not cycles
    if "--lazy" in which:
        lazy = lazy_imports()
        print(f"imports inside functions in {LAZY_FREE.relative_to(ROOT)}/: {len(lazy)}")
        for where in lazy:
            print("  ", where)
        ok &= not lazy
    if "--long" in which:
        long = long_functions()
        print(f"functions over {MAX_LINES} lines in {PACKAGE.relative_to(ROOT)}/: {len(long)}"
              f" ({sum(name in ALLOWED for name, _ in long)} allowed)")
        for name, n in long:
            print(f"   {n:4d}  {name}" + (f"  (allowed: {ALLOWED[name]})" if name in ALLOWED else ""))
        ok &= all(name in ALLOWED for name, _ in long)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
