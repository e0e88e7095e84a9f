"""The version of the harness code that shapes a run's numbers, for the run key.

A stored run may only be reused by code that would compute the same numbers. Besides the FMU
(keyed by its sha256) these are the harness modules a run executes: `harness.runs.run` and every
harness module it imports, directly or not (criteria, road generator and spectra, IRI
calibration, the FMU driver, the contract), plus the study's design. The set is found by
following the import statements, so a new import joins the key without anyone remembering to
add it; the version is the sha256 of those files' bytes.
"""

from __future__ import annotations

import ast
import hashlib
from functools import lru_cache
from pathlib import Path

#: The harness package, whose files are named relative to it.
PACKAGE = Path(__file__).resolve().parent.parent
ROOTS = ("runs/run", "study/design")


def _module_file(dotted: str) -> Path | None:
    """harness.road.generator -> .../harness/road/generator.py (None outside the package)."""
    parts = dotted.split(".")
    if parts[0] != PACKAGE.name:
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _dotted(path: Path) -> str:
    relative = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(relative.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[Path]:
    """Harness files imported by the module in path (absolute and relative imports)."""
    package = _dotted(path) if path.name == "__init__.py" else _dotted(path).rpartition(".")[0]
    found: set[Path] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names = [module] + [f"{module}.{alias.name}" for alias in node.names]
        else:
            continue
        for name in names:
            file = _module_file(name)
            if file is not None:
                found.add(file)
    return found


def result_modules() -> list[Path]:
    """The harness source files a run's numbers depend on, sorted."""
    todo = [PACKAGE / f"{name}.py" for name in ROOTS]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo.extend(_imports(path) - seen)
    return sorted(seen)


@lru_cache(maxsize=1)
def code_version() -> str:
    """sha256 (first 16 hex digits) over the names and bytes of result_modules()."""
    digest = hashlib.sha256()
    for path in result_modules():
        digest.update(str(path.relative_to(PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]
