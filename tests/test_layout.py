"""Which folder may import which (docs/architecture.md), read from every module's import statements,
and what a non-editable install carries (the packages and their YAML / XML files)."""

from __future__ import annotations

import ast
import fnmatch
import tomllib
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
PACKAGE_DIRS = PYPROJECT["tool"]["setuptools"]["package-dir"]
"""Import package -> folder: ``locomimic`` -> ``locomimic/``, ``locomimic.tasks`` -> ``tasks/`` ..."""

CLI = "locomimic.cli"
"""The commands: a layer of their own, on top of every folder and imported by none."""


def _layer(module: str) -> str | None:
    """The import layer of a ``locomimic`` module: its top-level folder's package, ``locomimic.cli``
    apart from the core (``locomimic``); None outside locomimic."""
    if module == CLI or module.startswith(CLI + "."):
        return CLI
    matches = [pkg for pkg in PACKAGE_DIRS if module == pkg or module.startswith(pkg + ".")]
    return max(matches, key=len) if matches else None


def _modules() -> dict[str, Path]:
    """Every module of the import package: dotted name -> file."""
    out = {}
    for pkg, folder in PACKAGE_DIRS.items():
        root = REPO / folder
        for path in root.rglob("*.py"):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join((pkg, *parts))] = path
    return out


def _imports(name: str, path: Path) -> set[str]:
    """The modules ``path`` imports anywhere (inside functions too), relative imports resolved."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module
            out.add(module)
            out.update(f"{module}.{alias.name}" for alias in node.names)  # ``from locomimic import tasks``
    return out


def _edges() -> dict[tuple[str, str], list[str]]:
    """``(layer, layer it imports) -> ["file: module", ...]`` over all modules, a layer's own imports left out."""
    edges: dict[tuple[str, str], list[str]] = defaultdict(list)
    for name, path in _modules().items():
        source = _layer(name)
        for module in _imports(name, path):
            target = _layer(module)
            if target is not None and target != source:
                edges[(source, target)].append(f"{path.relative_to(REPO)}: {module}")
    return edges


def _cycle(edges) -> list[str] | None:
    graph = defaultdict(set)
    for a, b in edges:
        graph[a].add(b)
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt] if nxt in path else [*path, nxt]
            if nxt not in state and (found := visit(nxt, [*path, nxt])):
                return found
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start, [start])):
            return found
    return None


def test_the_walk_sees_every_folder_and_its_imports():
    modules = _modules()
    for name in ("locomimic.registry", "locomimic.cli.train", "locomimic.agents.ppo.imitation",
                 "locomimic.tasks.passive_walker.curriculum.finetune", "locomimic.motions", "locomimic.robots"):
        assert name in modules, name
    edges = _edges()
    assert any("finetune.py: locomimic.agents.ppo.imitation" in e for e in edges[("locomimic.tasks", "locomimic.agents")])
    assert ("locomimic.agents", "locomimic") in edges and ("locomimic.tasks", "locomimic.robots") in edges


def test_no_import_circle_between_folders():
    edges = _edges()
    cycle = _cycle(edges)
    if cycle:
        hops = [f"{a} -> {b}: {edges[(a, b)][0]}" for a, b in zip(cycle, cycle[1:])]
        raise AssertionError("import circle between folders:\n  " + "\n  ".join(hops))


def test_agents_import_no_task():
    found = _edges().get(("locomimic.agents", "locomimic.tasks"), [])
    assert not found, "agents must not import tasks (take what a task defines as an argument):\n  " + "\n  ".join(found)


ALLOWED = {
    CLI: {"locomimic.motions", "locomimic.conf", "locomimic"},
    "locomimic.tasks": {"locomimic.agents", "locomimic.motions", "locomimic.robots", "locomimic.conf", "locomimic"},
    "locomimic.agents": {"locomimic"},
    "locomimic.motions": {"locomimic.robots", "locomimic"},
    "locomimic.robots": {"locomimic"},
    "locomimic.conf": set(),
    "locomimic": set(),
}
"""docs/architecture.md's table: what each layer may import. The core reaches tasks and agents through the
registries (entry points, at run time), the commands reach them the same way, and nothing imports the
commands."""


def test_each_folder_imports_only_the_folders_below_it():
    assert set(ALLOWED) == {CLI, *PACKAGE_DIRS}
    wrong = {edge: files for edge, files in _edges().items() if edge[1] not in ALLOWED[edge[0]]}
    assert not wrong, "\n".join(f"{a} -> {b}: {files[:3]}" for (a, b), files in wrong.items())


def test_every_package_and_its_data_files_are_installed():
    """``pip install .`` (not editable) carries every folder with an ``__init__.py`` and the YAML / XML
    files beside the modules (``agents/ppo/config.yaml``, ``conf/**``)."""
    setuptools = PYPROJECT["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    folders = {}
    for pkg, folder in PACKAGE_DIRS.items():
        for init in (REPO / folder).rglob("__init__.py"):
            folders[".".join((pkg, *init.parent.relative_to(REPO / folder).parts))] = init.parent
    assert set(folders) - listed == set(), "add to [tool.setuptools] packages in pyproject.toml"
    globs = setuptools["package-data"]
    data = [p for p in (REPO / "agents").rglob("*") if p.suffix in (".yaml", ".xml")]
    data += [p for p in (REPO / "conf").rglob("*.yaml")] + [p for p in (REPO / "robots").rglob("*.xml")]
    assert REPO / "agents" / "ppo" / "config.yaml" in data
    for path in data:
        pkg = next(name for name, folder in sorted(folders.items(), key=lambda kv: -len(kv[1].parts))
                   if folder in path.parents)
        rel = path.relative_to(folders[pkg]).as_posix()
        patterns = [*globs.get("*", []), *globs.get(pkg, [])]
        assert any(fnmatch.fnmatch(rel, g) and rel.count("/") == g.count("/") for g in patterns), (path, pkg, patterns)


def _is_dataclass(node: ast.ClassDef) -> bool:
    return any(isinstance(d, ast.Name) and d.id == "dataclass"
               or isinstance(d, ast.Call) and getattr(d.func, "id", None) == "dataclass" for d in node.decorator_list)


def test_every_config_field_has_a_docstring():
    """Each field of a ``*Cfg`` dataclass is followed by its docstring (what it is, its unit, its choices)."""
    fields, missing = 0, []
    for path in _modules().values():
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.ClassDef) and node.name.endswith("Cfg") and _is_dataclass(node)):
                continue
            for i, stmt in enumerate(node.body):
                if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
                    fields += 1
                    after = node.body[i + 1] if i + 1 < len(node.body) else None
                    if not (isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                            and isinstance(after.value.value, str)):
                        missing.append(f"{path.relative_to(REPO)}:{stmt.lineno} {node.name}.{stmt.target.id}")
    assert fields > 200, fields  # the walk found the configs
    assert not missing, "config fields without a docstring:\n" + "\n".join(missing)
