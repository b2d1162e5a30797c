"""The package's imports point down the layers and form no cycle (read from the source)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "trifinger_hrl"
#: cli → commands → experiments → diagnostics → evaluation → plots → training → planner →
#: skills → control → runtime / platform → top-level
RANK = {"cli": 11, "commands": 10, "experiments": 9, "diagnostics": 8, "evaluation": 7}
RANK |= {"plots": 6, "training": 5, "planner": 4, "skills": 3, "control": 2}
RANK |= {"runtime": 1, "platform": 1}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    """Module → the package's modules it imports (at any depth of the file)."""
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}

    def resolve(name: str) -> str | None:
        while name and name not in paths:
            name = name.rpartition(".")[0]
        return name if name and name != "trifinger_hrl" else None

    edges = {}
    for module, path in paths.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            targets |= {resolve(n) for n in names if n.startswith("trifinger_hrl")}
        edges[module] = {t for t in targets if t and t != module}
    return edges


def test_every_package_has_a_rank():
    packages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")} - {"cli"}
    assert packages == set(RANK) - {"cli"}


def _rank(module: str) -> int | None:
    parts = module.split(".")
    return RANK.get(parts[1]) if len(parts) > 1 else None


def test_no_relative_imports():
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            assert not (isinstance(node, ast.ImportFrom) and node.level), path


def test_no_import_runs_up_the_layers():
    upward = [
        (module, target)
        for module, targets in _imports().items()
        for target in targets
        if _rank(module) is not None and _rank(target) is not None and _rank(target) > _rank(module)
    ]
    assert upward == []


def test_no_import_cycle():
    edges = _imports()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for target in sorted(edges[module]):
            if state.get(target) == 1:
                cycle = path[path.index(target) :] + [target]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if target not in state:
                visit(target, path + [target])
        state[module] = 2

    for module in sorted(edges):
        if module not in state:
            visit(module, [module])
