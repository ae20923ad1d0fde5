"""The package's import graph, computed from the code, and the layout's rules checked on it.

The one rule of the layout: the import name ``pamgen.X`` lives in folder ``X/`` (and ``pamgen``
itself in ``pamgen/``), as pyproject.toml's ``[tool.setuptools.package-dir]`` declares.  Every
``.py`` file of those folders is a node; every ``import`` / ``from ... import`` of a pamgen module
is an edge, whether it stands at module level or inside a function (a deferred import is still a
dependency).  Imports under ``if TYPE_CHECKING:`` are edges for the layer rule (an annotation
depends on what it names) but not for cycles (they never run).

The rules (docs/architecture.md):

* layers, from the bottom up: core <- model <- codegen <- sim, firmware_c <- verify <- identify
  <- cli.  An import goes to the same package or to a lower layer, never up and never sideways
  between two packages of one layer;
* the independent plant (``pamgen.sim.rig``) imports nothing of ``pamgen.model`` but parameter
  loading: it is evidence because it was not derived from the model;
* no cycles: neither between modules nor between the folders and files of any one package;
* no package module imports ``tests``, ``tools`` or ``benchmarks``;
* no ``sys.path`` manipulation outside ``tests/conftest.py``.

Usage::

    .venv/bin/python -m tools.import_graph            # the summary and every violation
    .venv/bin/python -m tools.import_graph --picture docs/img/architecture.png
"""

from __future__ import annotations

import argparse
import ast
import sys
import tomllib
from collections import defaultdict
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the layers from the bottom up; packages that share a layer may not import each other
LAYERS: tuple[tuple[str, ...], ...] = (
    ("core",),
    ("model",),
    ("codegen",),
    ("sim", "firmware_c"),
    ("verify",),
    ("identify",),
    ("cli",),
)
#: packages that hold only data (no layer: nothing imports them as code)
DATA_PACKAGES = ("params", "scenarios", "data")
#: development folders that no package module may import
DEVELOPMENT = ("tests", "tools", "benchmarks")
#: what the independent plant may import of the model: parameter loading
RIG = "pamgen.sim.rig"
RIG_MAY_IMPORT = ("pamgen.model.param_io", "pamgen.model.param_errors", "pamgen.model.parameters")
#: the one file that may change ``sys.path`` (the tests' conftest)
SYS_PATH_ALLOWED = ("tests/conftest.py",)


def package_dirs(root: Path = ROOT) -> dict[str, str]:
    """Import name -> folder, as pyproject.toml declares it."""
    data = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    return dict(data["tool"]["setuptools"]["package-dir"])


def rule_violations(root: Path = ROOT) -> list[str]:
    """Where pyproject.toml's package map breaks the one rule, or misses a package."""
    bad = []
    dirs = package_dirs(root)
    for name, folder in dirs.items():
        want = "pamgen" if name == "pamgen" else name.removeprefix("pamgen.")
        if "." in want or folder != want:
            bad.append(f"package-dir: {name} = {folder!r}; the rule says {want!r}")
    listed = set(
        tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"][
            "packages"
        ]
    )
    found = set()
    for name, folder in dirs.items():
        base = root / folder
        for d in [base, *sorted(p for p in base.rglob("*") if p.is_dir())]:
            if "__pycache__" in d.parts or not any(f.is_file() for f in d.iterdir()):
                continue
            rel = d.relative_to(base).parts
            found.add(".".join((name, *rel)))
    for missing in sorted(found - listed):
        bad.append(f"packages: {missing} holds files but is not listed")
    for extra in sorted(listed - found):
        bad.append(f"packages: {extra} is listed but holds no files")
    return bad


@dataclass(frozen=True)
class Edge:
    """One import of a pamgen module by another."""

    source: str
    target: str
    line: int
    deferred: bool  #: inside a function (not at module level)
    type_only: bool  #: under ``if TYPE_CHECKING:``


@dataclass
class Graph:
    """Modules (import name -> repository path) and the imports between them."""

    modules: dict[str, str] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)
    #: imports of tests/tools/benchmarks by package modules: (module, line, name)
    development: list[tuple[str, int, str]] = field(default_factory=list)
    #: files that touch sys.path: (path, line)
    sys_path: list[tuple[str, int]] = field(default_factory=list)


def _module_files(root: Path) -> Iterator[tuple[str, Path]]:
    for name, folder in package_dirs(root).items():
        for path in sorted((root / folder).rglob("*.py")):
            rel = path.relative_to(root / folder).with_suffix("").parts
            if rel and rel[-1] == "__init__":
                rel = rel[:-1]
            yield ".".join((name, *rel)), path


def _imports(tree: ast.Module, module: str, is_pkg: bool) -> Iterator[tuple[str, int, bool, bool]]:
    """(imported name, line, deferred, type_only) of every import statement in ``tree``."""

    def walk(
        node: ast.AST, deferred: bool, type_only: bool
    ) -> Iterator[tuple[str, int, bool, bool]]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                for a in child.names:
                    yield a.name, child.lineno, deferred, type_only
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    parts = module.split(".") if is_pkg else module.split(".")[:-1]
                    parts = parts[: len(parts) - child.level + 1]
                    base = ".".join([*parts, base] if base else parts)
                for a in child.names:  # a module by its name, else the names' module
                    yield f"{base}.{a.name}", child.lineno, deferred, type_only
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                yield from walk(child, True, type_only)
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.body:
                    yield from walk(ast.Module(body=[stmt], type_ignores=[]), deferred, True)
                for stmt in child.orelse:
                    yield from walk(ast.Module(body=[stmt], type_ignores=[]), deferred, type_only)
            else:
                yield from walk(child, deferred, type_only)

    yield from walk(tree, False, False)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _touches_sys_path(tree: ast.Module) -> Iterator[int]:
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and node.attr == "path"
            and isinstance(node.value, ast.Name)
            and node.value.id == "sys"
        ):
            yield node.lineno


def build_graph(root: Path = ROOT) -> Graph:
    """Parse every module of the package and every development file (for ``sys.path``)."""
    g = Graph()
    trees = {}
    for name, path in _module_files(root):
        g.modules[name] = path.relative_to(root).as_posix()
        trees[name] = (ast.parse(path.read_text(encoding="utf-8")), path.name == "__init__.py")
    for name, (tree, is_pkg) in trees.items():
        seen: set[tuple[str, int]] = set()
        for imported, line, deferred, type_only in _imports(tree, name, is_pkg):
            top = imported.split(".")[0]
            if top in DEVELOPMENT:
                g.development.append((name, line, imported))
                continue
            target = _resolve(imported, g.modules)
            if target is None or target == name or (target, line) in seen:
                continue
            seen.add((target, line))
            g.edges.append(Edge(name, target, line, deferred, type_only))
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith((".venv/", "build/", ".git/")) or rel in SYS_PATH_ALLOWED:
            continue
        try:
            tree = ast.parse(path.read_text(encoding="utf-8"))
        except (SyntaxError, UnicodeDecodeError):
            continue
        g.sys_path += [(rel, line) for line in _touches_sys_path(tree)]
    return g


def _resolve(name: str, modules: dict[str, str]) -> str | None:
    """The longest module prefix of a dotted name (``pamgen.a.b.func`` -> ``pamgen.a.b``).

    ``from pamgen.a import b`` depends on the module ``pamgen.a.b`` when there is one, else on
    ``pamgen.a`` (``b`` a name defined there); that a package's ``__init__`` runs first is
    Python's doing, not a dependency of the importer.
    """
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        cand = ".".join(parts[:i])
        if cand in modules:
            return cand
    return None


def package_of(module: str) -> str:
    """The layer package of a module: ``pamgen.sim.rig.physics`` -> ``sim``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "pamgen"


def layer_of(module: str) -> int | None:
    """Index of the module's layer in :data:`LAYERS` (None for the root and data packages)."""
    pkg = package_of(module)
    for i, members in enumerate(LAYERS):
        if pkg in members:
            return i
    return None


def layer_violations(g: Graph) -> list[str]:
    """Upward and sideways imports, and the independent plant's imports of the model."""
    bad = []
    for e in g.edges:
        ls, lt = layer_of(e.source), layer_of(e.target)
        where = f"{g.modules[e.source]}:{e.line}"
        if ls is None or lt is None:
            if package_of(e.target) != "pamgen" or e.target != "pamgen":
                if ls is None and package_of(e.source) in DATA_PACKAGES:
                    bad.append(f"{where}: a data package imports {e.target}")
            continue
        if lt > ls:
            bad.append(f"{where}: {e.source} ({package_of(e.source)}) imports {e.target} (higher)")
        elif lt == ls and package_of(e.source) != package_of(e.target):
            bad.append(f"{where}: {e.source} imports {e.target} (another package of its layer)")
        if (e.source.startswith(RIG + ".") or e.source == RIG) and e.target.startswith(
            "pamgen.model"
        ):
            if e.target not in RIG_MAY_IMPORT:
                bad.append(f"{where}: the independent plant imports {e.target} (the model)")
    return bad


def _cycles(nodes: Iterable[str], edges: Iterable[tuple[str, str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan, iterative)."""
    adj: dict[str, set[str]] = defaultdict(set)
    for a, b in edges:
        if a != b:
            adj[a].add(b)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for start in sorted(set(nodes)):
        if start in index:
            continue
        work = [(start, iter(sorted(adj[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif nxt not in index:
                index[nxt] = low[nxt] = counter
                counter += 1
                stack.append(nxt)
                on_stack.add(nxt)
                work.append((nxt, iter(sorted(adj[nxt]))))
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
    return out


def cycle_violations(g: Graph) -> list[str]:
    """Cycles between modules, and between the children (files, folders) of each package."""
    run = [(e.source, e.target) for e in g.edges if not e.type_only]
    bad = [f"module cycle: {' <-> '.join(c)}" for c in _cycles(g.modules, run)]
    packages = {m for m in g.modules if g.modules[m].endswith("__init__.py")}
    for pkg in sorted(packages):
        child_edges = set()
        for a, b in run:
            ca, cb = _child(a, pkg), _child(b, pkg)
            if ca and cb and ca != cb:
                child_edges.add((ca, cb))
        kids = {c for e in child_edges for c in e}
        for c in _cycles(kids, child_edges):
            bad.append(f"folder cycle in {pkg}: {' <-> '.join(c)}")
    return bad


def _child(module: str, package: str) -> str | None:
    """The direct child of ``package`` that holds ``module`` (None if outside it)."""
    if not module.startswith(package + "."):
        return None
    return package + "." + module[len(package) + 1 :].split(".")[0]


def all_violations(root: Path = ROOT) -> list[str]:
    """Every broken rule of the layout, one line each."""
    g = build_graph(root)
    bad = rule_violations(root) + layer_violations(g) + cycle_violations(g)
    bad += [f"{g.modules[m]}:{line}: a package module imports {n}" for m, line, n in g.development]
    bad += [f"{p}:{line}: sys.path is changed outside tests/conftest.py" for p, line in g.sys_path]
    return bad


def folder_edges(g: Graph) -> dict[tuple[str, str], int]:
    """Import counts between the layer packages (and ``sim.rig``), for the picture."""
    counts: dict[tuple[str, str], int] = defaultdict(int)
    for e in g.edges:
        a, b = _box(e.source), _box(e.target)
        if a != b:
            counts[(a, b)] += 1
    return dict(counts)


def _box(module: str) -> str:
    return "sim/rig" if module == RIG or module.startswith(RIG + ".") else package_of(module)


def draw(g: Graph, path: Path) -> None:
    """The layers and the imports between them, as a matrix ordered by layer.

    Rows import columns; the packages stand in layer order (bottom layer first), so a layered
    graph fills only the cells below the diagonal: a cell above it would be an upward import,
    one inside a grey block a sideways one.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    order = [p for members in LAYERS for p in members]
    order.insert(order.index("sim"), "sim/rig")
    counts = folder_edges(g)
    sizes: dict[str, int] = defaultdict(int)
    for m in g.modules:
        sizes[_box(m)] += 1
    n = len(order)
    fig, ax = plt.subplots(figsize=(7.5, 6.2))
    layer_of_box: dict[str, float] = {p: i for i, members in enumerate(LAYERS) for p in members}
    layer_of_box["sim/rig"] = layer_of_box["sim"] - 0.5  # the plant: a layer below the loop
    for i, a in enumerate(order):
        for j, b in enumerate(order):
            same_layer = layer_of_box[a] == layer_of_box[b] and a != b
            shade = "#dddddd" if same_layer else ("#f4f4f4" if j > i else "white")
            ax.add_patch(plt.Rectangle((j, i), 1, 1, fc=shade, ec="#bbbbbb", lw=0.5))
            k = counts.get((a, b), 0)
            if k:
                bad = j > i or same_layer
                ax.add_patch(
                    plt.Rectangle(
                        (j, i),
                        1,
                        1,
                        fc="#c0392b" if bad else "#3a5a8c",
                        alpha=min(1.0, 0.25 + k / 40),
                    )
                )
                ax.text(
                    j + 0.5,
                    i + 0.5,
                    str(k),
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if k > 12 else "black",
                )
    labels = [f"{p}/ ({sizes[p]})" for p in order]
    ax.set_xticks([j + 0.5 for j in range(n)], order, rotation=45, ha="right", fontsize=8)
    ax.set_yticks([i + 0.5 for i in range(n)], labels, fontsize=8)
    ax.set_xlim(0, n)
    ax.set_ylim(n, 0)
    ax.set_xlabel("imported package (layers bottom-up, left to right)", fontsize=8)
    ax.set_ylabel("importing package (modules)", fontsize=8)
    ax.set_title(
        f"pamgen's import graph: {len(g.modules)} modules, {len(g.edges)} imports;\n"
        "every import goes to a lower layer (below the diagonal, none in red)",
        fontsize=9,
    )
    ax.set_aspect("equal")
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Print the graph's size and every violation; optionally draw the picture."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--picture", metavar="PNG", help="draw the layers and their imports")
    args = ap.parse_args(argv)
    g = build_graph()
    deferred = sum(e.deferred for e in g.edges)
    print(f"{len(g.modules)} modules, {len(g.edges)} imports ({deferred} inside functions)")
    for (a, b), n in sorted(folder_edges(g).items()):
        print(f"  {a:>10} -> {b:<10} {n}")
    bad = all_violations()
    for line in bad:
        print(line)
    if args.picture:
        draw(g, Path(args.picture))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
