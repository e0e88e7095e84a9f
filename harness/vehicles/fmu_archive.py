"""FMU archives written reproducibly: sorted entries, fixed timestamps, the user's file mode.

The same contents give the same bytes, hence the same sha256, which runs are keyed by. Used by
build.py for every FMU it builds and by `harness road-fmu` and `harness ssp`.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

from ..atomic_file import write_atomically

FIXED_ZIP_TIME = (2021, 1, 16, 0, 0, 0)  # the dissertation's date; any constant will do


def fixed_zip(entries: dict[str, bytes]) -> bytes:
    """The archive of entries (archive name -> bytes); binaries are executable."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as target:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith((".so", ".dll")) else 0o644) << 16
            target.writestr(info, entries[name])
    return buffer.getvalue()


def write_fixed_zip(path: Path, entries: dict[str, bytes]) -> Path:
    """Write the archive of entries to path atomically."""
    return write_atomically(Path(path), fixed_zip(entries))
