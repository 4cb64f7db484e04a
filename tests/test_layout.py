"""The package's layout shows the pipeline: a module imports only from its left.

source text → syntax → (highlight) → types → compiler → world → genome →
evolution → show → experiment → cli. The highlighter reads syntax's word lists
and show's pages use it, so it ranks between syntax and types. Shared leaves
(errors, files, console, semantics) sit at the far left; the subcommands'
``command.py`` modules must not import the CLI that imports them (issue 10,
item 12).
"""

from __future__ import annotations

import ast
from pathlib import Path

import gpdsl

PACKAGE = Path(gpdsl.__file__).parent

#: Left to right. Equal ranks may import each other only inside one layer.
RANK = {
    "errors": 0, "files": 0, "grammars": 0, "console": 1, "syntax": 2, "highlight": 2.5,
    "types": 3, "examples": 3.5, "lint": 4, "semantics": 4, "compiler": 5, "world": 6, "genome": 7,
    "evolution": 8, "show": 9, "experiment": 10, "strategies": 11, "notebook": 11, "lsp": 11,
    "cli": 12, "__main__": 12,
}


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "gpdsl"


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "gpdsl":
                # `from gpdsl import semantics` imports the submodule; the version
                # string is the package's own and imports nothing.
                out += [(node.lineno, f"gpdsl.{a.name}") for a in node.names
                        if a.name != "__version__"]
            elif node.module.startswith("gpdsl."):
                out.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("gpdsl.")]
    return out


def test_every_module_imports_only_from_its_left() -> None:
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(rel.parts).removesuffix(".__init__")
        if module == "gpdsl":
            continue  # the public façade re-exports every stage
        here = _layer(module)
        assert here in RANK, f"{module}: a new layer; give it a rank in {__file__}"
        for line, target in _imports(path):
            there = _layer(target)
            assert there in RANK, f"{module}:{line} imports an unknown layer {target}"
            if RANK[there] > RANK[here]:
                wrong.append(f"{rel}.py:{line}: {module} ({here}) imports {target} ({there})")
    assert not wrong, "imports against the pipeline:\n" + "\n".join(wrong)


def test_no_subcommand_imports_the_cli() -> None:
    for path in PACKAGE.rglob("command.py"):
        targets = [t for _, t in _imports(path)]
        assert "gpdsl.cli" not in targets, path
