"""Which files of its --out folder a command may replace: only those it wrote itself.

compare writes results.csv, comparison.csv, report.md and report.html whole, and beside them
compare.json, its record of the sha256 of each file as written. Before any run it refuses a
folder holding one of those files that compare.json does not record (a sweep's or reproduce's
results, a user's own report, a file edited since): replacing it would lose someone's work.
The record is written before the files, listing old and new sha256, and again after them with
the new ones only, so that a kill at any moment leaves every file recognised for a rerun.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..atomic_file import write_atomically
from ..cli_common import UsageError

#: The files compare replaces whole on every run.
OUTPUTS = ("results.csv", "comparison.csv", "report.md", "report.html")
RECORD = "compare.json"
RECORD_FORMAT = "road-damage compare folder 1"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class OwnedFolder:
    """The output files one command replaces whole in its folder, and its record of them."""

    def __init__(
        self,
        out: Path,
        outputs: tuple[str, ...] = OUTPUTS,
        record: str = RECORD,
        command: str = "compare",
    ) -> None:
        self.out, self.outputs, self.record, self.command = out, outputs, out / record, command

    def _recorded(self) -> dict[str, list[str]]:
        """File name -> the sha256s the record lists for it; nothing if absent or damaged."""
        try:
            record = json.loads(self.record.read_bytes())
            files = record["files"] if record["format"] == RECORD_FORMAT else {}
            return {str(name): [str(sha) for sha in shas] for name, shas in files.items()}
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return {}

    def check(self) -> None:
        """Refuse, before any run, a folder with an output file the command did not write."""
        recorded = self._recorded()
        for name in self.outputs:
            path = self.out / name
            if not path.exists():
                continue
            if path.is_file() and _sha256(path.read_bytes()) in recorded.get(name, ()):
                continue
            why = (
                f"its sha256 is not among those {self.record} records: another command wrote it"
                " or it was edited since"
                if recorded
                else f"there is no readable {self.record}, {self.command}'s record of the files"
                " it wrote"
            )
            raise UsageError(
                f"--out {self.out}: {path} was not written by {self.command} ({why}); choose"
                " another folder or move the file away"
            )

    def _write_record(self, files: dict[str, list[str]]) -> None:
        text = json.dumps({"format": RECORD_FORMAT, "files": files}, indent=1)
        write_atomically(self.record, text)

    def write(self, texts: dict[str, str]) -> None:
        """Replace the output files with texts (name -> content), recording each."""
        payloads = {name: text.encode("utf-8") for name, text in texts.items()}
        new = {name: _sha256(data) for name, data in payloads.items()}
        old = self._recorded()
        both = {name: list(dict.fromkeys([*old.get(name, []), sha])) for name, sha in new.items()}
        self._write_record(both)
        for name, data in payloads.items():
            write_atomically(self.out / name, data)
        self._write_record({name: [sha] for name, sha in new.items()})


def check_folder(out: Path) -> None:
    """compare's check: refuse a folder with an output file that compare did not write."""
    OwnedFolder(out).check()


def write_files(out: Path, texts: dict[str, str]) -> None:
    """Replace compare's output files with texts (name -> content), recording each."""
    OwnedFolder(out).write(texts)
