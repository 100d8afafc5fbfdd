"""The house's import rules, read statically from the source (every import, also inside functions):
no circles between the project's modules, no import from a lower package to a higher one, the
product imports no research module, the study engine nothing of the command line, no `mgu`
command module another, and nothing in `mgu_policy/robot/` (what the robot computer runs) imports
torch or MuJoCo."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("kitchen_sim", "mgu_policy", "benchmarks", "research")
# a package may import the ones listed (kitchen_sim and mgu_policy know nothing of each other)
MAY_IMPORT = {"kitchen_sim": set(), "mgu_policy": set(), "benchmarks": {"kitchen_sim", "mgu_policy"},
              "research": {"kitchen_sim", "mgu_policy", "benchmarks"}}
TORCH_FREE = "mgu_policy.robot"  # the wing `pip install --no-deps` on a robot computer runs
# the `mgu` modules every command may import; the rest are commands, and only the parser imports them
CLI_SHARED = {"benchmarks.cli", "benchmarks.cli.common", "benchmarks.cli.args", "benchmarks.cli.errors",
              "benchmarks.cli.vocabulary", "benchmarks.cli.plugin"}
CLI_PARSERS = {"benchmarks.cli.main", "benchmarks.cli.entry"}


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            mods[name.removesuffix(".__init__")] = path
    return mods


MODULES = _modules()


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """(the project's modules, the top-level names of everything else) that `path` imports."""
    own, other = set(), set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                target = full if full in MODULES else node.module
                (own.add(target) if target in MODULES else other.add(node.module.split(".")[0]))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                (own.add(alias.name) if alias.name in MODULES else other.add(alias.name.split(".")[0]))
    return own, other


GRAPH = {m: _imports(p) for m, p in MODULES.items()}


def _cycles() -> list[list[str]]:
    edges = {m: {t for t in own if t != m} for m, (own, _) in GRAPH.items()}
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):  # Tarjan's strongly connected components (recursive: the graph is shallow)
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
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
                found.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_there_are_no_import_circles():
    assert _cycles() == []


def test_no_package_imports_one_above_it():
    wrong = sorted((m, t) for m, (own, _) in GRAPH.items() for t in own
                   if t.split(".")[0] != m.split(".")[0] and t.split(".")[0] not in MAY_IMPORT[m.split(".")[0]])
    assert wrong == []


def test_the_product_imports_no_research_module_and_the_engine_nothing_of_the_cli():
    product = [m for m in GRAPH if not m.startswith("research")]
    assert sorted((m, t) for m in product for t in GRAPH[m][0] if t.startswith("research")) == []
    below_cli = [m for m in GRAPH if m.startswith("benchmarks.") and not m.startswith("benchmarks.cli")]
    assert sorted((m, t) for m in below_cli for t in GRAPH[m][0] if t.startswith("benchmarks.cli")) == []


def test_no_command_module_imports_another():
    commands = [m for m in GRAPH if m.startswith("benchmarks.cli.") and m not in CLI_SHARED | CLI_PARSERS]
    assert len(commands) >= 4
    wrong = sorted((m, t) for m in [*commands, *CLI_SHARED] for t in GRAPH[m][0]
                   if t.startswith("benchmarks.cli.") and t not in CLI_SHARED)
    assert wrong == []


def test_the_robot_wing_imports_neither_torch_nor_mujoco():
    roots = [m for m in GRAPH if m == TORCH_FREE or m.startswith(TORCH_FREE + ".")]
    reached, todo = set(), list(roots)
    while todo:
        m = todo.pop()
        if m not in reached:
            reached.add(m)
            todo += [t for t in GRAPH[m][0] if t.startswith("mgu_policy")]
    heavy = sorted((m, lib) for m in reached for lib in GRAPH[m][1] if lib in ("torch", "mujoco"))
    assert heavy == [] and len(roots) >= 4, (heavy, sorted(reached))


def test_the_graph_sees_the_imports_it_checks():
    """The reader is not blind: known edges are found, a planted circle would be."""
    assert "mgu_policy.registry" in GRAPH["mgu_policy.robot.runtime"][0]
    assert "benchmarks.protocol.agents" in GRAPH["benchmarks.protocol.labels"][0]
    assert "torch" in GRAPH["mgu_policy.mgu.model"][1]
