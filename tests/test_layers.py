"""Layering: library modules do not reach up into the CLI."""
import ast
from pathlib import Path

import lbganim

PKG = Path(lbganim.__file__).parent


def imported_modules(path):
    """Every module ``path`` imports, except inside ``main()`` (a ``python -m`` entry point
    may hand over to the CLI)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = {id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) and f.name == "main"
            for n in ast.walk(f)}
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            yield "." * node.level + (node.module or "")
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names)


def test_library_modules_do_not_import_the_cli():
    offenders = []
    for path in PKG.rglob("*.py"):
        if "cli" in path.relative_to(PKG).parts or path.name == "__main__.py":
            continue
        for mod in imported_modules(path):
            if mod.lstrip(".").split(".")[0] == "cli" or mod.startswith("lbganim.cli"):
                offenders.append(f"{path.relative_to(PKG)} imports {mod}")
    assert not offenders, offenders
