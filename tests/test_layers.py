"""The package's layers hold by test: no module imports a layer above its own, and the baselines
follow the one rule of docs/reference/package-layout.md (they import only the layers up to
``task``: never the kernels, the fleet, the world, the environment or the VecEnv)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Lowest first; a module may import its own layer and those below it.
LAYERS = [{"util", "validation", "registry", "backend", "extras"}, {"dynamics", "comms"},
          {"task", "analysis"}, {"kernels"}, {"baselines", "core"}, {"visual"},
          {"environment", "vector", "subproc_vector", "envs", "torchrl"}, {"learning"},
          {"app", "__main__"}]
RANK = {part: rank for rank, parts in enumerate(LAYERS) for part in parts}
#: The baselines' rule: what they may import is their own package and the layers up to and
#: including ``task``'s.
BASELINES_ALLOWED = {part for part, rank in RANK.items() if rank <= RANK["task"]} | {"baselines"}


def imports(path: Path) -> set[str]:
    """Absolute names of what ``path`` imports (relative imports resolved)."""
    package = path.with_suffix("").parts[:-1]
    found = set()
    for node in ast.walk(ast.parse((ROOT / path).read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else ()
            module = ".".join((*base, *(node.module.split(".") if node.module else ())))
            found |= {module} | {f"{module}.{alias.name}" for alias in node.names}
    return found


def layer(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if parts[0] == "auv_formation_env" and len(parts) > 1 else None


def modules(top: str) -> list[Path]:
    """The package's modules, relative to the checkout (so test ids read as paths)."""
    return sorted(p.relative_to(ROOT) for p in (ROOT / top).rglob("*.py"))


@pytest.mark.parametrize("path", modules("auv_formation_env"), ids=Path.as_posix)
def test_no_module_imports_a_layer_above_its_own(path):
    own = layer(".".join(path.with_suffix("").parts))
    if own is None or own == "__init__":
        return
    upward = sorted(name for name in imports(path) if layer(name) in RANK
                    and RANK[layer(name)] > RANK[own])
    assert not upward, f"{path} ({own}) imports upward: {upward}"


@pytest.mark.parametrize("path", modules("auv_formation_env/baselines"), ids=Path.as_posix)
def test_baselines_import_only_the_layers_up_to_task(path):
    bad = sorted(name for name in imports(path)
                 if layer(name) is not None and layer(name) not in BASELINES_ALLOWED)
    assert not bad, f"{path} imports {bad}"


def test_every_package_folder_has_a_layer():
    folders = {p.stem for p in (ROOT / "auv_formation_env").iterdir()
               if (p.suffix == ".py" or (p / "__init__.py").exists()) and p.stem != "__init__"}
    assert folders <= set(RANK), f"no layer for {sorted(folders - set(RANK))}"


@pytest.mark.parametrize("path", modules("auv_formation_env"), ids=Path.as_posix)
def test_every_import_of_the_package_names_a_module_that_exists(path):
    """A relative import one dot short (easy after a move) fails only when its line runs."""
    import importlib.util

    missing = []
    for name in imports(path):
        if name.split(".")[0] != "auv_formation_env":
            continue
        try:
            found = importlib.util.find_spec(name) is not None
        except ModuleNotFoundError:
            found = False
        parent = name.rpartition(".")[0]
        if not found and not (parent and importlib.util.find_spec(parent) is not None):
            missing.append(name)  # neither a module nor a name inside one
    assert not missing, f"{path} imports what does not exist: {missing}"


#: Pairs of one layer that must not import each other (vehicles know nothing of links, and the
#: channel nothing of vehicles).
APART = (("dynamics", "comms"),)


@pytest.mark.parametrize("path", modules("auv_formation_env"), ids=Path.as_posix)
def test_dynamics_and_comms_do_not_import_each_other(path):
    own = layer(".".join(path.with_suffix("").parts))
    for a, b in APART:
        other = {a: b, b: a}.get(own)
        if other is not None:
            bad = sorted(n for n in imports(path) if layer(n) == other)
            assert not bad, f"{path} ({own}) imports {other}: {bad}"


#: Most lines a module may have: a longer one holds more than one job.
MAX_LINES = 400


@pytest.mark.parametrize("top", ["auv_formation_env", "train"])
def test_every_module_is_under_the_line_bound(top):
    long = {p.as_posix(): n for p in modules(top)
            if (n := len((ROOT / p).read_text().splitlines())) >= MAX_LINES}
    assert not long, f"modules of {MAX_LINES} lines or more: {long}"
