"""The package's import graph and module sizes (issue 14): parsed with ``ast``, no import executed.

Rules: no import cycle between modules; nothing in the library imports ``elcaps.cli``; ``robot/``
and ``geometry/`` import nothing from ``check/``, ``fitting/``, ``validation/``, ``tools/``,
``paper/``; no module over :data:`MAX_LINES` lines except the numba kernel files listed in
:data:`KERNEL_FILES` with the reason.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "elcaps"
MAX_LINES = 400

#: Numba kernel files allowed over MAX_LINES: a compiled kernel inlines its helpers only when they
#: are in reach of one njit compilation unit, and splitting a kernel file across modules breaks
#: numba's on-disk cache invalidation (cache=True tracks the defining file only).
KERNEL_FILES = {
    "elcaps/check/kernels.py": "the checker's batched kernels (kinematics + every pair kind in one prange loop)",
    "elcaps/fitting/_kernels.py": "the fitters' compiled searches (ellipse solves, Nelder-Mead, support sweeps)",
    "elcaps/geometry/narrowphase/kernels.py": "the narrow phase's compiled dispatch over the shape kinds",
}

#: Modules over MAX_LINES that still wait for their split (each a measured line count; see the CHANGELOG).
PENDING_SPLIT: dict[str, str] = {}

LOWER = ("elcaps.robot", "elcaps.geometry")
UPPER = ("elcaps.check", "elcaps.fitting", "elcaps.validation", "elcaps.tools", "elcaps.paper")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def imports(path: Path, known: set[str], type_checking: bool = False) -> set[str]:
    """elcaps modules ``path`` imports, module level and inside functions (``TYPE_CHECKING`` blocks
    only with ``type_checking``); ``from pkg import name`` counts ``pkg.name`` when that is a module."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    skip: set[int] = set()
    if not type_checking:
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                skip.update(id(n) for b in node.body for n in ast.walk(b))
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name and name != mod:
                out.add(name)
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {m: imports(p, known) for m, p in mods.items()}


def _edges_ignoring_parents(g: dict[str, set[str]]) -> dict[str, set[str]]:
    # a module importing a sibling runs its package's __init__ first; that is not an arrow of ours
    return {m: {t for t in ts if not _within(m, t)} for m, ts in g.items()}


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for t in sorted(g.get(n, ())):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state and (found := visit(t)):
                return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(g):
        if n not in state and (found := visit(n)):
            return found
    return None


def test_the_parser_sees_imports():
    """The rules below rest on the parser: it must see module-level and function-level imports."""
    g = graph()
    assert "elcaps.robot.model" in g["elcaps.check.checker"]
    assert "elcaps.check.checker" in g["elcaps.collision_matrix.sampling"]  # a function-level import
    assert "elcaps.fitting" in g["elcaps.collision_matrix.matrix"]  # ``from ..fitting import fit`` in a function
    assert "elcaps.collision_matrix.sampling" in g["elcaps.collision_matrix.audit"]  # a relative import
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_no_import_cycle():
    cycle = find_cycle(_edges_ignoring_parents(graph()))
    assert cycle is None, " -> ".join(cycle or [])


def test_no_cycle_through_type_checking_imports_either():
    mods = modules()
    g = {m: imports(p, set(mods), type_checking=True) for m, p in mods.items()}
    # TYPE_CHECKING imports never run; they may point up (annotations), but not into cli/
    for m, ts in g.items():
        if not _within(m, "elcaps.cli"):
            assert not any(_within(t, "elcaps.cli") for t in ts), m


def test_library_does_not_import_cli():
    bad = {m: sorted(t for t in ts if _within(t, "elcaps.cli"))
           for m, ts in graph().items() if not _within(m, "elcaps.cli")}
    assert not {m: ts for m, ts in bad.items() if ts}


def test_lower_layers_do_not_import_upper_ones():
    bad = {}
    for m, ts in graph().items():
        if any(_within(m, low) for low in LOWER):
            up = sorted(t for t in ts if any(_within(t, u) for u in UPPER))
            if up:
                bad[m] = up
    assert not bad


@pytest.mark.parametrize("name", sorted(modules()))
def test_module_size(name):
    path = modules()[name]
    rel = str(path.relative_to(SRC))
    n = len(path.read_text().splitlines())
    if rel in KERNEL_FILES:
        return
    if rel in PENDING_SPLIT:
        pytest.xfail(f"{rel}: {n} lines, split pending ({PENDING_SPLIT[rel]})")
    assert n <= MAX_LINES, f"{rel} has {n} lines (> {MAX_LINES}): split it or, for a numba kernel file, list it"


def test_exception_lists_are_current():
    """Every listed file exists; a pending split that got done must leave the list."""
    for rel in list(KERNEL_FILES) + list(PENDING_SPLIT):
        assert (SRC / rel).is_file(), rel
    for rel in PENDING_SPLIT:
        assert len((SRC / rel).read_text().splitlines()) > MAX_LINES, f"{rel} is split: remove it from PENDING_SPLIT"


TESTS = Path(__file__).resolve().parent

#: Test modules that still import another test module (move the shared helper to tests/helpers.py).
PENDING_TEST_IMPORTS: set[tuple[str, str]] = set()


def _test_module_imports() -> set[tuple[str, str]]:
    """(importer, imported) pairs among the test modules, by ``ast``."""
    names = {p.stem for p in TESTS.glob("test_*.py")}
    found = set()
    for path in TESTS.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
            found.update((path.stem, t.split(".")[0]) for t in targets if t.split(".")[0] in names)
    return found


def test_test_modules_do_not_import_each_other():
    """Shared test helpers live in tests/helpers.py; a test module never imports another one."""
    found = _test_module_imports()  # the pending pair being found shows the scan sees imports
    assert found <= PENDING_TEST_IMPORTS, sorted(found - PENDING_TEST_IMPORTS)
    assert PENDING_TEST_IMPORTS <= found, f"fixed, remove from PENDING_TEST_IMPORTS: {PENDING_TEST_IMPORTS - found}"
