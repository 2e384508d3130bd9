"""The package layout's import rules, read from the source (every import statement, including
those inside functions and under ``TYPE_CHECKING``).

``app -> robot -> controllers`` and ``app -> controllers``; ``controllers`` imports neither
``robot`` nor ``app``; ``controllers.cbf`` and ``controllers.navigation`` never import each
other and the ``controllers`` base modules neither; no import cycle between modules.
"""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("app", "controllers", "robot", "static_scenes")


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The project modules ``name`` imports (a ``from package import module`` counts as the
    module; relative imports resolved)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                       for a in node.names]  # fmt: skip
        else:
            continue
        found.update(t for t in targets if t.split(".")[0] in PACKAGES)
    return found - {name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _edges(src: str, dst: str) -> list[str]:
    return sorted(
        f"{a} imports {b}"
        for a, deps in GRAPH.items()
        for b in deps
        if (a == src or a.startswith(src + ".")) and (b == dst or b.startswith(dst + "."))
    )


def test_the_graph_sees_every_kind_of_import():
    assert len(MODULES) > 80
    # a module-level import, one inside a function and a "from package import module"
    assert "controllers.navigation.footstep_map" in GRAPH["robot.biped"]
    assert "robot.biped" in GRAPH["app.runs.walkers"]  # imported inside BipedWalker.__init__
    assert "app.web.edits" in GRAPH["app.web.live"]


def test_controllers_import_neither_robot_nor_app():
    assert _edges("controllers", "robot") + _edges("controllers", "app") == []


def test_robot_does_not_import_app():
    assert _edges("robot", "app") == []


def test_the_two_controller_stacks_never_import_each_other():
    cbf, nav = "controllers.cbf", "controllers.navigation"
    assert _edges(cbf, nav) + _edges(nav, cbf) == []


def test_the_controllers_base_imports_neither_stack():
    base = [m for m, path in MODULES.items() if path.parent == ROOT / "controllers"]
    assert base, "no base modules found"
    bad = [
        f"{m} imports {d}"
        for m in base
        for d in GRAPH[m]
        if d.startswith(("controllers.cbf", "controllers.navigation"))
    ]
    assert bad == []


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(GRAPH.get(v, ())):
            if w not in GRAPH:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    saved = dict(GRAPH)
    try:
        GRAPH["controllers.errors"] = {"controllers.results"}
        GRAPH["controllers.results"] = {"controllers.errors"}
        assert ["controllers.errors", "controllers.results"] in _cycles()
    finally:
        GRAPH.clear()
        GRAPH.update(saved)


def test_no_import_cycles_between_modules():
    assert _cycles() == []


def test_the_planner_side_of_the_robot_needs_no_mujoco():
    # the step model, scene checks and the walker's published limits and foot run without it
    code = (
        "import sys, app.runs.session, app.scenes.scene, robot.gait_config, robot.mjcf\n"
        "robot.mjcf.foot_geometry(); robot.gait_config.GaitConfig().limits\n"
        "print('mujoco' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"
