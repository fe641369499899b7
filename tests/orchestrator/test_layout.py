"""The package's shape, as docs/architecture.md states it: small functions, one direction of
imports, fmpy's private API in one module."""
from __future__ import annotations

import ast
from pathlib import Path

import uavcosim

PKG = Path(uavcosim.__file__).parent
MAX_LINES = 80
LONG_ON_PURPOSE = {("engine/algorithm.py", "run_loop")}  # the hot loop; its docstring says why


def _modules():
    for f in sorted(PKG.rglob("*.py")):
        yield str(f.relative_to(PKG)), ast.parse(f.read_text(encoding="utf-8"))


def _imports(tree: ast.AST) -> list[str]:
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out += [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            out.append("." * n.level + (n.module or ""))
    return out


def test_no_function_is_longer_than_80_lines_but_the_hot_loop():
    long = [(mod, n.name, n.end_lineno - n.lineno + 1) for mod, tree in _modules() for n in ast.walk(tree)
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and n.end_lineno - n.lineno + 1 > MAX_LINES]
    assert [(m, f) for m, f, _ in long if (m, f) not in LONG_ON_PURPOSE] == [], long


def test_the_paper_subpackage_is_imported_only_by_the_report_command():
    users = sorted(mod for mod, tree in _modules() if not mod.startswith("paper/")
                   and any("paper" in name.split(".") for name in _imports(tree)))
    assert users == ["cmd_report.py"]


def test_fmpy_private_api_only_in_the_instance_wrapper():
    users = sorted(mod for mod, tree in _modules()
                   if any(isinstance(n, ast.Attribute) and n.attr == "_functions" for n in ast.walk(tree))
                   or any(name.startswith(("fmpy.fmi1", "fmpy.logging")) for name in _imports(tree)))
    assert users == ["fmi/instance.py"]


def test_the_library_does_not_import_the_cli_commands():
    users = sorted(mod for mod, tree in _modules() if not mod.startswith("cmd_") and mod != "cli.py"
                   and any(name.lstrip(".").startswith("cmd_") or ".cmd_" in name for name in _imports(tree)))
    assert users == []


def test_no_module_of_ours_shadows_a_standard_library_module():
    """A module named like the standard library's (say ``types.py``) is imported in its place by
    any script run from its folder, and by ctypes inside an FMU's Python: never name one so."""
    import sys

    import uavcosim_fmus

    shadowing = [str(f) for root in (PKG, Path(uavcosim_fmus.__file__).parent) for f in root.rglob("*")
                 if (f.suffix == ".py" or f.is_dir() and (f / "__init__.py").is_file())
                 and f.stem in sys.stdlib_module_names]
    assert shadowing == []


def _paper_import_graph() -> dict[str, set[str]]:
    """module -> the modules of the paper subpackage it imports (at the top or inside a function)."""
    paper = {f.stem for f in (PKG / "paper").glob("*.py")} - {"__init__"}
    graph = {}
    for name in paper:
        tree = ast.parse((PKG / "paper" / f"{name}.py").read_text(encoding="utf-8"))
        deps = set()
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom) and n.level == 1:
                deps |= {n.module.split(".")[0]} if n.module else {a.name for a in n.names}
            elif isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("uavcosim.paper."):
                deps.add(n.module.split(".")[2])
        graph[name] = deps & paper
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import circle, each as the path that closes it (depth-first from each module)."""
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        for dep in sorted(graph[node]):
            if dep in path:
                cycles.append(path[path.index(dep):] + [dep])
            else:
                visit(dep, path + [dep])

    for start in sorted(graph):
        visit(start, [start])
    return cycles


def test_the_paper_subpackage_imports_one_way():
    """The reports' shape (manifest -> campaigns -> data -> statistics -> figures, document ->
    the report): no module of orchestrator/paper/ reaches itself through its imports, so a new
    report adds modules on top, never a circle."""
    graph = _paper_import_graph()
    assert "flight_data" in graph["flight_document"]  # the graph is read at all
    assert _cycles(graph) == []
    # the check can fail: the old circle (flight_document importing from flight) is found
    graph["flight_document"] = graph["flight_document"] | {"flight"}
    assert ["flight", "flight_document", "flight"] in _cycles(graph)


def _is_sys_executable(node: ast.AST) -> bool:
    return isinstance(node, ast.Attribute) and node.attr == "executable" and isinstance(node.value, ast.Name) and node.value.id == "sys"


def _safe_flags(node: ast.AST, tree: ast.AST) -> bool:
    """The argument after ``sys.executable``: ``-P`` or ``-I`` (or ``-IS``...), or ``*name`` where every
    list (or if-else of lists) assigned to ``name`` in the module starts so."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, str) and node.value.startswith("-") and ("P" in node.value or "I" in node.value)
    if isinstance(node, ast.Starred) and isinstance(node.value, ast.Name):
        values = [n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                  and any(isinstance(t, ast.Name) and t.id == node.value.id for t in n.targets)]
        lists = [b for v in values for b in ((v.body, v.orelse) if isinstance(v, ast.IfExp) else (v,))]
        return bool(lists) and all(isinstance(x, ast.List) and x.elts and _safe_flags(x.elts[0], tree) for x in lists)
    return False


def test_no_python_process_of_ours_starts_with_its_folder_or_the_cwd_on_sys_path():
    """Every ``[sys.executable, ...]`` command line in the package and the components passes -P or -I:
    a script's folder (``python x.py``) or the cwd (``python -m``) first on sys.path lets a file there
    named like a standard-library module replace it (the wheel's probe imported ``fmi/types.py`` as
    ``types``); tests/wheel/smoke.sh runs everything from a folder holding such files."""
    import uavcosim_fmus

    unsafe = []
    for root in (PKG, Path(uavcosim_fmus.__file__).parent):
        for f in sorted(root.rglob("*.py")):
            tree = ast.parse(f.read_text(encoding="utf-8"))
            for n in ast.walk(tree):
                if isinstance(n, ast.List) and n.elts and _is_sys_executable(n.elts[0]):
                    if len(n.elts) < 2 or not _safe_flags(n.elts[1], tree):
                        unsafe.append(f"{f.relative_to(root.parent)}:{n.lineno}")
    assert unsafe == []
