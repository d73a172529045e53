"""The shape of the package: no private names across modules, layers imported one way."""

from __future__ import annotations

import ast
from pathlib import Path

import workbench

ROOT = Path(workbench.__file__).parent

#: Layers, lowest first (STYLE.md): a module may import its own layer and those below it.
LAYERS = {
    "errors": 0,
    "fsio": 0,
    "cli": 0,  # the console and one-sentence error helpers of every entry point
    "reference": 0,  # the paper's numbers (data)
    "data": 1,
    "models": 2,
    "metrics": 2,  # scores use the models' frequency and DMD helpers
    "filters": 3,
    "baselines": 4,
    "estimate": 5,
    "live": 6,
    "analysis": 6,
    "rank_window": 6,
    "results": 7,
    "summary": 7,
    "config": 8,
    "hydra_callbacks": 8,
    "runs": 9,
    "tune": 9,
    "report": 10,
    "__main__": 11,
}


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = [p for p in rel.parts if p != "__init__"]
        yield path, ".".join(["workbench", *parts]), ast.parse(path.read_text())


def _imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("workbench"):
                yield node.module, [a.name for a in node.names], node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("workbench"):
                    yield a.name, [], node.lineno


def test_no_module_imports_another_modules_private_names():
    bad = []
    for path, name, tree in _modules():
        for module, names, line in _imports(tree):
            if module == name:
                continue
            private = [n for n in names if n.startswith("_") and not n.endswith("__")]
            bad += [f"{path.name}:{line} {module}.{n}" for n in private]
    assert not bad, "private names imported across modules: " + ", ".join(bad)


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.get(parts[1]) if len(parts) > 1 else None


def test_layers_are_imported_one_way():
    up = []
    for _path, name, tree in _modules():
        mine = _layer(name)
        if mine is None or name.endswith(".__main__"):  # entry points sit at the edge
            continue
        for module, _, line in _imports(tree):
            theirs = _layer(module)
            if theirs is not None and theirs > mine:
                up.append(f"{name}:{line} imports {module}")
    assert not up, "upward imports: " + "; ".join(up)


def test_every_top_level_module_has_a_layer():
    tops = {p.relative_to(ROOT).parts[0].removesuffix(".py") for p in ROOT.rglob("*.py")}
    assert tops - {"__init__"} <= set(LAYERS), tops - set(LAYERS)
