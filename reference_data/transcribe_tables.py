"""Transcribe the dissertation's published tables into reference_data/ (run once, output committed).

Reads ../shared/seed/dissertation.md (tab-separated tables) and writes:
- appendix_e.csv: Tables E.1-E.19 in long form (table, group, speed_kmh, crossfall_pct, iri, value);
- appendix_d.csv: Tables D.1-D.8 (table, row, case, value);
- table_b1.csv: the lateral tyre characteristic.
Rows whose cell count does not match the header (conversion damage in the source) are skipped
and listed in transcription_notes.md, so that no value is ever guessed.

Usage: python reference_data/transcribe_tables.py [path/to/dissertation.md]
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_SOURCE = HERE.parent.parent / "shared" / "seed" / "dissertation.md"
IRIS = (0.5, 1, 2, 3, 4, 5, 6, 8, 10)
GROUP_NAMES = (
    "Front Left",
    "Front Right",
    "Rear Left",
    "Rear Right",
    "Front",
    "Rear",
    "Left",
    "Right",
)


def number(cell: str) -> float:
    """'30 588' -> 30588.0; '-0.33' -> -0.33."""
    return float(cell.replace(" ", "").replace("\u2212", "-"))


def is_number(cell: str) -> bool:
    return re.fullmatch(r"-?[\d ]+(\.\d+)?", cell.strip()) is not None and cell.strip() != ""


def table_blocks(lines: list[str], prefix: str) -> dict[str, list[str]]:
    """Table id -> the lines from its caption to the next caption or blank-blank gap."""
    blocks: dict[str, list[str]] = {}
    current = None
    for line in lines:
        match = re.match(rf"^Table ({prefix}\.\d+):", line)
        if match:
            current = match.group(1)
            blocks[current] = []
            continue
        if current is not None:
            if re.match(r"^(Table [A-Z]\.\d+:|Figure |\[Tables)", line):
                current = None
                continue
            blocks[current].append(line)
    return blocks


def parse_appendix_e(block: list[str], table: str, notes: list[str]) -> list[dict]:
    header = " ".join(block[:6])
    groups = []
    for cell in re.split(r"\t+", header):
        name = cell.strip()
        if name in GROUP_NAMES:
            groups.append(name.lower().replace(" ", "_"))
    if not groups:
        groups = ["all"]
    rows = []
    speed = None
    for line in block:
        cells = [c for c in line.split("\t")]
        first = cells[0].strip()
        if first.endswith("km/h"):
            speed = int(first.split()[0])
        if speed is None:
            continue
        values = [c.strip() for c in cells[1:] if c.strip() != ""]
        if not values or not all(is_number(c) for c in values):
            continue
        crossfall, data = int(number(values[0])), values[1:]
        if len(data) != 9 * len(groups):
            notes.append(
                f"Table {table}, {speed} km/h, {crossfall} % crossfall: {len(data)} values where"
                f" {9 * len(groups)} were expected; row skipped"
            )
            continue
        jump = _column_shift(table, data, len(groups))
        if jump:
            notes.append(
                f"Table {table}, {speed} km/h, {crossfall} % crossfall: {jump}; row skipped"
            )
            continue
        for g, group in enumerate(groups):
            for i, iri in enumerate(IRIS):
                rows.append(
                    {
                        "table": table,
                        "group": group,
                        "speed_kmh": speed,
                        "crossfall_pct": crossfall,
                        "iri": iri,
                        "value": number(data[9 * g + i]),
                    }
                )
    return rows


def _column_shift(table: str, data: list[str], n_groups: int) -> str:
    """Detect the column shift seen in the source's 60 km/h rows of Tables E.1 and E.3.

    Mean forces (E.1, E.2) and their left/right differences (E.3) change smoothly with IRI;
    a jump between neighbouring IRI columns means a value slid into the wrong group.
    """
    if table not in ("E.1", "E.2", "E.3"):
        return ""
    values = [number(c) for c in data]
    for g in range(n_groups):
        group = values[9 * g : 9 * g + 9]
        for a, b in zip(group, group[1:]):
            limit = 0.02 * abs(a) if table != "E.3" else 1.0
            if abs(b - a) > limit:
                return f"jump {a} -> {b} between neighbouring IRI columns (shifted column)"
    return ""


def parse_appendix_d(block: list[str], table: str) -> list[dict]:
    cases = None
    rows = []
    for line in block:
        cells = [c.strip() for c in line.split("\t")]
        if cases is None and any("IRI" in c for c in cells):
            cases = [c for c in cells if c]
            continue
        if (
            cases
            and cells
            and cells[0]
            and len(cells) > 1
            and all(is_number(c) for c in cells[1:] if c)
        ):
            values = [c for c in cells[1:] if c]
            if len(values) == len(cases):
                for case, value in zip(cases, values):
                    rows.append(
                        {"table": table, "row": cells[0], "case": case, "value": number(value)}
                    )
    return rows


def main(argv: list[str]) -> int:
    source = Path(argv[1]) if len(argv) > 1 else DEFAULT_SOURCE
    lines = source.read_text(encoding="utf-8").splitlines()
    notes: list[str] = []
    e_rows = []
    for table, block in table_blocks(lines, "E").items():
        if int(table.split(".")[1]) <= 19:
            e_rows += parse_appendix_e(block, table, notes)
    d_rows = []
    for table, block in table_blocks(lines, "D").items():
        d_rows += parse_appendix_d(block, table)
    write(HERE / "appendix_e.csv", e_rows)
    write(HERE / "appendix_d.csv", d_rows)
    b1 = table_blocks(lines, "B")["B.1"]
    loads = [number(c) for c in b1[1].split("\t")[1:] if c.strip()]
    b_rows = []
    for line in b1[3:]:
        cells = [c.strip() for c in line.split("\t") if c.strip()]
        if len(cells) == len(loads) + 1 and all(is_number(c) for c in cells):
            for load, force in zip(loads, cells[1:]):
                b_rows.append(
                    {"slip_deg": number(cells[0]), "load_n": load, "lateral_n": number(force)}
                )
    write(HERE / "table_b1.csv", b_rows)
    (HERE / "transcription_notes.md").write_text(
        "# Transcription notes\n\nWritten by transcribe_tables.py from the converted dissertation."
        " Rows listed here were damaged in the PDF conversion and are left out rather than"
        " guessed.\n\n" + "".join(f"- {n}\n" for n in notes),
        encoding="utf-8",
    )
    print(
        f"appendix E: {len(e_rows)} values, appendix D: {len(d_rows)}, B.1: {len(b_rows)};"
        f" {len(notes)} rows skipped"
    )
    return 0


def write(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
