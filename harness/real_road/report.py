"""report.md of a real-road run, and the figure's text box: what was read from the CRG file,
the criteria, and what each steady piece of the road does to the two wheel paths."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from ..markdown import markdown_table

#: Criteria in the text box and the report, beside the per-wheel mean and DLC.
HEADLINE = ("A4_L_p95", "A4_R_p95", "pd_A4_p95")


def _g(value: float, digits: int = 4) -> str:
    return f"{value:.{digits}g}"


def balance_speed_kmh(crossfall_pct: float, curvature_1_km: float, g_m_s2: float) -> float:
    """v = sqrt(g tan(psi) / kappa) [km/h] where the road is tilted into the curve (there the
    lateral specific force vanishes); nan on a straight or with adverse crossfall."""
    kappa = curvature_1_km / 1000.0
    tilt = crossfall_pct / 100.0  # tan(psi); + = left side lower, into a left-hand curve
    if kappa == 0.0 or tilt * kappa <= 0.0:
        return math.nan
    return 3.6 * math.sqrt(g_m_s2 * tilt / kappa)


def figure_text(read: dict, row: dict, labels: tuple[str, ...], pieces: pd.DataFrame) -> str:
    """The text box: the criteria, then the road and the run in a few lines."""
    lines = ["criteria (test section)", ""]
    lines += ["wheel  mean kN    DLC"]
    for label in labels:
        lines.append(f"{label:5s} {row[f'mean_{label}'] / 1000:8.2f} {row[f'dlc_{label}']:7.4f}")
    lines.append("")
    lines += [f"{name:10s} {row[name]:8.4g}" for name in HEADLINE]
    lines.append("(A4 / static A4; pd in %)")
    if len(pieces):
        lines += ["", "steady pieces: L-R [kN]"]
        axles = [c for c in pieces.columns if c.startswith("L-R_")]
        head = " ".join(f"{c[4:-3]:>5s}" for c in axles)
        lines.append(f"{'u from-to m':13s} {head}")
        for piece in pieces.to_dict("records"):
            values = " ".join(f"{piece[c]:5.1f}" for c in axles)
            lines.append(f"{piece['u_from_m']:5.0f}-{piece['u_to_m']:<7.0f} {values}")
            lines.append(f"  {piece['piece']}")
    lines += [
        "",
        f"road   {_short(Path(read['road']).name)}",
        f"       {read['encoding']}, {_g(read['length_m'])} m, du {_g(read['u_increment_m'])} m",
        f"       stations every {_g(read['spacing_m'])} m",
        f"curv.  {1000 * read['curvature_min_1_m']:.3g} .. {1000 * read['curvature_max_1_m']:.3g}"
        " 1/km",
        f"cross. {read['crossfall_min_pct']:.3g} .. {read['crossfall_max_pct']:.3g} %",
        f"speed  {row['speed_kmh']:g} km/h",
        f"lane   offset {row['lane_offset_m']:g} m, track {row['track_m']:g} m",
        f"FMU    {_short(Path(row['fmu']).name)}",
        f"       sha256 {row['fmu_sha256'][:12]}",
    ]
    if row["ignored"]:
        lines += ["", "NOTE: the FMU has no geometry", "inputs: curves and crossfall", "ignored"]
    return "\n".join(lines)


def _short(path: str, width: int = 30) -> str:
    return path if len(path) <= width else "..." + path[-(width - 3) :]


def _read_table(read: dict) -> pd.DataFrame:
    stations = f"every {_g(read['spacing_m'])} m"
    if read["resampled"]:
        stations += (
            f", finer than the file's {_g(read['u_increment_m'])} m: heights and geometry"
            " interpolated linearly between its cross sections (as OpenCRG evaluates the surface)"
        )
    else:
        stations += ", at the file's cross sections"
    radius = read["min_radius_m"]
    rows = [
        ("file", f"`{read['road']}`" + (" (the project's demo road)" if read["demo_road"] else "")),
        ("sha256", f"`{read['road_sha256']}`"),
        ("encoding", read["encoding"]),
        ("u range", f"{_g(read['u_start_m'])} to {_g(read['u_end_m'])} m"),
        ("length", f"{_g(read['length_m'])} m"),
        ("u increment", f"{_g(read['u_increment_m'])} m"),
        ("stations driven", stations),
        ("surface across", f"v = {_g(read['v_right_m'])} to {_g(read['v_left_m'])} m (+ = left)"),
        ("crossfall from", read["crossfall_from"]),
        (
            "crossfall",
            f"{read['crossfall_min_pct']:.3g} to {read['crossfall_max_pct']:.3g} %"
            " (+ = left side lower)",
        ),
        (
            "curvature",
            f"{1000 * read['curvature_min_1_m']:.4g} to {1000 * read['curvature_max_1_m']:.4g}"
            " 1/km (+ = curving left)"
            + (f", sharpest radius {radius:.4g} m" if math.isfinite(radius) else ""),
        ),
        ("heading change", f"{read['heading_change_rad']:.4g} rad"),
        (
            "elevation change",
            f"{_g(read['elevation_change_m'])} m (the reference line's slope: removed, the"
            " models have no grade)",
        ),
    ]
    return pd.DataFrame(rows, columns=["read", "value"])


def _criteria_table(row: dict, labels: tuple[str, ...]) -> pd.DataFrame:
    rows = [(f"mean_{t} [kN]", row[f"mean_{t}"] / 1000) for t in labels]
    rows += [(f"dlc_{t}", row[f"dlc_{t}"]) for t in labels]
    rows += [(name, row[name]) for name in HEADLINE]
    rows += [(k, v) for k, v in row.items() if k.startswith("pd_A4_p95_g")]
    return pd.DataFrame(rows, columns=["criterion", "value"])


def _pieces_text(pieces: pd.DataFrame, g_m_s2: float) -> str:
    if not len(pieces):
        return (
            "The road has no piece of constant curvature and crossfall long enough to average the"
            " loads over (at least the wheelbase plus 40 m): the figure shows them along the"
            " road.\n"
        )
    table = pieces.copy()
    speeds = [
        balance_speed_kmh(p.crossfall_pct, p.curvature_1_km, g_m_s2) for p in pieces.itertuples()
    ]
    table["balance_kmh"] = ["" if math.isnan(v) else f"{v:.3g}" for v in speeds]
    text = (
        "Mean tyre loads on each piece of constant curvature and crossfall, trimmed by the"
        " wheelbase and 20 m at both ends so that every axle has been on it a while (roll and"
        " bounce settled). `lateral_m_s2` is the lateral specific force g sin(psi) - V^2 kappa"
        " cos(psi), psi = atan(crossfall), + = toward the left: the load moves to the wheels on"
        " the side it points to, in proportion. `balance_kmh` is the speed at which the"
        " superelevation cancels the curve (v^2 = g R e, where the road tilts into it); above"
        " it the outer wheels carry more, below it the inner ones.\n\n"
    )
    return text + markdown_table(table, "{:.4g}")


def report_text(
    command: str,
    read: dict,
    row: dict,
    labels: tuple[str, ...],
    pieces: pd.DataFrame,
    g_m_s2: float,
    files: list[str],
) -> str:
    """report.md: the run in a sentence, the figure, what was read, the criteria, the pieces."""
    head = (
        f"# Real road: {read['road']}\n\n"
        f"`{command}`\n\n"
        f"{row['fmu']} drove the wheel paths at v = {row['lane_offset_m']:g} +- "
        f"{row['track_m'] / 2:g} m at {row['speed_kmh']:g} km/h, with the road's crossfall and"
        f" curvature as its road_crossfall and road_curvature inputs. Test section u ="
        f" {row['section_start_u_m']:.6g} to {row['section_end_u_m']:.6g} m (the last axle"
        " crosses all of it); criteria as `harness drive` computes them, normalised by the"
        " vehicle's own static aggregates.\n\n"
    )
    for note in (row["ignored"], row["notes"]):
        if note:
            head += f"**Note: {note}.**\n\n"
    return (
        head
        + "![the road's geometry, the wheel paths' heights and the tyre forces](figure.png)\n\n"
        + "## What was read from the CRG file\n\n"
        + markdown_table(_read_table(read))
        + "\n## Criteria\n\n"
        + markdown_table(_criteria_table(row, labels), "{:.6g}")
        + "\n## What the curves do to the two wheel paths\n\n"
        + _pieces_text(pieces, g_m_s2)
        + "\n## Files\n\n"
        + "".join(f"- `{name}`\n" for name in files)
    )
