"""The harness's architecture: wings in layers, and no import circle between modules."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {
    "gcrl_bench": ROOT / "gcrl_bench",
    "gcrl_bench.envs": ROOT / "envs",
    "gcrl_bench.baselines": ROOT / "baselines",
}
# each wing may import only the wings before it
LAYERS = ["envs", "baselines", "run", "report", "board", "cli"]


def modules() -> dict[str, Path]:
    found = {}
    for package, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            if package == "gcrl_bench" and parts[0] in ("envs", "baselines"):
                continue
            name = ".".join((package, *parts)).removesuffix(".__init__")
            found[name] = path
    return found


def imports(path: Path, known: set[str]) -> dict[str, bool]:
    """The gcrl_bench modules a file imports: name -> whether at the top of the module."""
    tree, found = ast.parse(path.read_text()), {}
    top = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
        else:
            continue
        for name in names:
            while name not in known and "." in name:
                name = name.rsplit(".", 1)[0]
            if name in known and name != "gcrl_bench":
                found[name] = found.get(name, False) or id(node) in top
    return found


MODULES = modules()
GRAPH = {name: imports(path, set(MODULES)) for name, path in MODULES.items()}


def wing(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_the_harness_is_in_wings():
    flat = [m for m in MODULES if m.count(".") == 1 and m.split(".")[1] not in LAYERS]
    assert flat == [], f"modules outside a wing: {flat}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_wing_imports_only_the_wings_below_it(module):
    own = wing(module)
    if own is None:
        return
    above = [m for m in GRAPH[module] if wing(m) and LAYERS.index(wing(m)) > LAYERS.index(own)]
    assert above == [], f"{module} ({own}) imports from a wing above it: {above}"


def test_no_module_imports_itself_through_others():
    state: dict[str, str] = {}

    def visit(module, path):
        state[module] = "open"
        for other in GRAPH[module]:
            if state.get(other) == "open":
                cycle = path[path.index(other) :] + [other]
                raise AssertionError("import circle: " + " -> ".join(cycle))
            if other not in state:
                visit(other, [*path, other])
        state[module] = "done"

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [module])
