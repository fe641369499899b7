"""The bundle's import scan (fmus/bundle.py): which of our modules a module imports, found by
walking statements only (imports are statements), the same as a walk over every node."""
from __future__ import annotations

import ast
import textwrap
from pathlib import Path

from uavcosim_fmus import bundle

FMUS = Path(bundle.__file__).resolve().parent


def _every_import(tree: ast.AST) -> list[ast.AST]:
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]


def test_imports_at_any_depth_are_found():
    source = textwrap.dedent("""
        import uavcosim_fmus.core.a
        def f():
            from .b import x
            class C:
                def g(self):
                    try:
                        import uavcosim_fmus.core.c
                    except ImportError:
                        from uavcosim_fmus.core import d
                    finally:
                        pass
            with open("x"):
                if True:
                    for _ in ():
                        while False:
                            from ..core import e
        match 1:
            case 1:
                import uavcosim_fmus.core.f
    """)
    found = bundle._imported(ast.parse(source), ("components",))
    assert {("core", "a"), ("components", "b"), ("core", "c"), ("core", "d"), ("core", "e"), ("core", "f")} <= found


def test_the_statement_walk_sees_every_import_of_our_modules():
    for f in sorted(FMUS.rglob("*.py")):
        tree = ast.parse(f.read_text(encoding="utf-8"))
        statements = [n for n in bundle._statements(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
        assert len(statements) == len(_every_import(tree)), f
