"""The import graph: no cycle, lazy imports included; a network imports no simulator; reading a results file needs
no torch; the task registry imports the tasks (and the simulator) only when it is asked."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import ROOT

# the package and the sibling folders it holds as subpackages (workbench/analysis -> ../analysis, ...)
PACKAGES = {"workbench": ROOT / "workbench", "workbench.analysis": ROOT / "analysis",
            "workbench.recorders": ROOT / "recorders", "workbench.scenes": ROOT / "scenes", "workbench.urdf": ROOT / "urdf"}


def modules() -> dict[str, Path]:
    found = {}
    for pkg, folder in PACKAGES.items():
        for p in folder.rglob("*.py"):
            if pkg == "workbench" and p.relative_to(folder).parts[0] in ("analysis", "recorders", "scenes", "urdf"):
                continue                                 # reached through the link: the sibling's own entry has it
            parts = [*p.relative_to(folder).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join([pkg, *parts])] = p
    return found


def type_checking_blocks(tree: ast.AST) -> set[int]:
    """Line numbers of imports under `if TYPE_CHECKING:`, which never run."""
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", None)) == "TYPE_CHECKING":
            lines |= {n.lineno for b in node.body for n in ast.walk(b) if isinstance(n, (ast.Import, ast.ImportFrom))}
    return lines


def graph() -> dict[str, set[str]]:
    """module -> the modules it imports, at the top or inside a function; `from a.b import c` imports a.b (its
    __init__ where a.b is a package) and a.b.c where that is a module."""
    mods = modules()
    edges: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text())
        skip = type_checking_blocks(tree)
        deps: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import) and node.lineno not in skip:
                deps |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.lineno not in skip:
                if node.level:
                    base = name.split(".")[: -node.level + (1 if path.name == "__init__.py" else 0) or None]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                deps.add(mod)
                deps |= {f"{mod}.{a.name}" for a in node.names}
        edges[name] = {d for d in deps if d in mods and d != name}
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected set of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_the_walker_finds_a_cycle_and_a_lazy_import(tmp_path):
    a = {"p.a": {"p.b"}, "p.b": {"p.a"}, "p.c": set()}
    assert cycles(a) == [["p.a", "p.b"]]
    edges = graph()
    assert "workbench.policies" in edges["workbench.train.trainer"]          # a lazy import, inside build()
    assert "workbench.analysis.eval.closed_loop" in edges["workbench.analysis.eval.evaluate"]


def test_no_import_cycle():
    assert cycles(graph()) == []


def test_analysis_is_imported_by_no_core_module():
    edges = graph()
    core = [m for m in edges if not m.startswith("workbench.analysis")]
    assert [m for m in core if any(d.startswith("workbench.analysis") for d in edges[m])] == []


def loaded_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    return set(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout.split())


def test_a_network_imports_no_simulator_and_results_need_no_torch():
    nets = loaded_after("import workbench.policies.msrnet.model, workbench.policies.bc.model, workbench.models")
    assert "torch" in nets and not {"pybullet", "workbench.world", "workbench.tasks.pour"} & nets
    results = loaded_after("import workbench.analysis.eval.results, workbench.analysis.stats.compare, "
                           "workbench.analysis.report.markdown")
    assert not {"torch", "pybullet"} & results
    tasks = loaded_after("import workbench.tasks")
    assert "workbench.tasks.pour" not in tasks and "pybullet" not in tasks
    asked = loaded_after("from workbench.tasks import TASKS; list(TASKS)")
    assert "workbench.tasks.pour" in asked


@pytest.mark.parametrize("command,flags", [("collect", ["--out", "x.hdf5"]), ("info", ["x.hdf5"]),
                                           ("heatmap", ["--results", "r.json"]), ("compare", ["a.json", "b.json"]),
                                           ("tables", ["--runs", "runs"]), ("evaluate", ["--checkpoint", "b.pt"])])
def test_the_cli_builds_a_command_without_torch_where_its_flags_need_none(command, flags):
    """Only the command being run has its flags built, an analysis command's too: torch's import is seconds that
    `workbench heatmap` or `collect` would pay at every call just to parse (evaluate imports it when it runs)."""
    loaded = loaded_after(f"from workbench.cli import build_parser; "
                          f"assert build_parser({command!r}).parse_args({[command, *flags]!r}).command == {command!r}")
    assert "torch" not in loaded
    assert ("workbench.analysis.commands" in loaded) == (command in ("heatmap", "compare", "tables", "evaluate"))
