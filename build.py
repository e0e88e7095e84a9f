"""Build every FMU in fmu_src/ into build/<Name>.fmu.

Convention: `fmu_src/<Name>.py` defines the pythonfmu slave class `<Name>`, and its physics lives
in the package `fmu_src/<name>_lib/` (lower case), which is shipped in the FMU's resources.
The archive is written reproducibly (fixed timestamps, sorted entries), so the same sources
give the same FMU sha256, which is what results are keyed by.

Usage: python build.py [--dest build] [Name ...]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
FMU_SRC = ROOT / "fmu_src"
FIXED_ZIP_TIME = (2021, 1, 16, 0, 0, 0)  # the dissertation's date; any constant will do


def fmu_sources() -> dict[str, Path]:
    """Name -> script of every FMU in fmu_src/ (scripts whose name starts upper case)."""
    return {p.stem: p for p in sorted(FMU_SRC.glob("*.py")) if p.stem[:1].isupper()}


def _normalise_zip(path: Path) -> None:
    """Rewrite the archive with sorted entries and fixed timestamps."""
    with zipfile.ZipFile(path) as source:
        entries = sorted(
            (info.filename, source.read(info.filename))
            for info in source.infolist()
            if not info.is_dir() and "__pycache__" not in info.filename
        )
    with tempfile.NamedTemporaryFile(dir=path.parent, delete=False, suffix=".fmu") as handle:
        temporary = Path(handle.name)
    with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in entries:
            info = zipfile.ZipInfo(name, FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            target.writestr(info, data)
    temporary.replace(path)


def build(name: str, script: Path, dest: Path) -> Path:
    """Build one FMU and return its path."""
    from pythonfmu.builder import FmuBuilder

    library = FMU_SRC / f"{name.lower()}_lib"
    project_files = [library] if library.is_dir() else []
    if str(FMU_SRC) not in sys.path:
        sys.path.insert(0, str(FMU_SRC))
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{name}.fmu"
    FmuBuilder.build_FMU(script, dest=target, project_files=project_files)
    _normalise_zip(target)
    return target


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="FMUs to build (default: all)")
    parser.add_argument("--dest", type=Path, default=ROOT / "build")
    args = parser.parse_args(argv)
    sources = fmu_sources()
    unknown = sorted(set(args.names) - set(sources))
    if unknown:
        print(f"build.py: no FMU named {', '.join(unknown)} in {FMU_SRC}", file=sys.stderr)
        return 2
    for name in args.names or sources:
        path = build(name, sources[name], args.dest)
        print(
            f"built {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}"
            f"  sha256 {sha256(path)[:16]}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
