"""Files that are either wholly there or not at all.

A result file is written to a temporary file in its own folder and renamed into place, so a
reader (or a second process) sees the old file or the new one, never half of one, and a kill
mid-write leaves only a stray `*.tmp`. The file gets the mode any new file of the user gets
(0666 less the umask), not the 0600 of a temporary file.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path


def _current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_current_umask()


def write_atomically(path: Path, data: str | bytes) -> Path:
    """Write data (text as UTF-8) to path atomically, creating its folders, and return path.

    An OSError names path (not the temporary file, which the user never asked for).
    """
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    temporary = None
    created = []  # the folders this write makes, innermost first
    folder = path.parent
    while not folder.exists():
        created.append(folder)
        folder = folder.parent
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
        )
        with os.fdopen(handle, "wb") as stream:
            stream.write(payload)
        os.chmod(temporary, _MODE)
        os.replace(temporary, path)
    except BaseException as error:
        if temporary is not None:
            Path(temporary).unlink(missing_ok=True)
        for folder in created:  # innermost first: a failed write leaves no empty folders
            with contextlib.suppress(OSError):
                folder.rmdir()
        if isinstance(error, OSError):
            named = type(error)(error.errno, f"cannot write {path}: {error.strerror}")
            named.output_path = path  # for cli's one line on a full disk
            raise named from None
        raise
    return path


def save_figure_atomically(fig, path: Path, dpi: int) -> Path:
    """A matplotlib figure, rendered in memory and written with write_atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png")
    return write_atomically(path, buffer.getvalue())
