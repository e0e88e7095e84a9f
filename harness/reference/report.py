"""The validation report: Tables D.1-D.8 beside the published values, and trace plots."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..atomic_file import save_figure_atomically, write_atomically  # noqa: E402
from ..markdown import markdown_to_html  # noqa: E402
from ..vehicles.fmu_runner import file_sha256  # noqa: E402
from .metrics import metric_row  # noqa: E402
from .validate import FLOOR_MINIMUM, FLOOR_SHARE_OF_DLC  # noqa: E402

TITLES = {
    "D.1": "Average absolute error of vertical tyre forces, 0 % crossfall, no anti-roll bar [%]",
    "D.2": "Average absolute error of first power aggregate forces, 0 % crossfall [%]",
    "D.3": "Average absolute error of fourth power aggregate forces, 0 % crossfall [%]",
    "D.4": "DLC error, 0 % crossfall [%]",
    "D.5": "Average absolute error of vertical tyre forces with crossfall [%]",
    "D.6": "Average absolute error of first power aggregate forces with crossfall [%]",
    "D.7": "Average absolute error of fourth power aggregate forces with crossfall [%]",
    "D.8": "DLC error with crossfall [%]",
    "Fig. D.17": "300 mm eccentric load, 5 % crossfall, IRI 2, 80 km/h [%]",
}


def _table_markdown(part: pd.DataFrame) -> str:
    cases = list(dict.fromkeys(part.case))
    lines = ["| | " + " | ".join(cases) + " |", "|---|" + "---:|" * len(cases)]
    for metric in dict.fromkeys(part.metric):
        cells = []
        for case in cases:
            row = part[(part.case == case) & (part.metric == metric)].iloc[0]
            mark = "" if row.within else f" **over {row['limit']:.2f}**"
            published = f"{row.published:.2f}" if np.isfinite(row.published) else "-"
            cells.append(f"{row.ours:.2f} ({published}){mark}")
        kind = {"force": "force", "A1": "A1", "A4": "A4", "dlc": "DLC"}[metric.split("_")[0]]
        lines.append(f"| {kind}: {metric_row(metric)[2]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _plot_case(name, time, ours, reference, case, out: Path) -> Path:
    speed = case.parameters["speed"]
    lead = case.meta["lead_in_m"]
    window = (time >= lead / speed) & (time <= (lead + 200.0) / speed)
    distance = time[window] * speed - lead
    panels = [
        ("Fz_fl", "front left tyre force [kN]", 1e-3),
        ("Fz_rl", "rear left tyre force [kN]", 1e-3),
        ("Fy_f", "front axle lateral force [kN]", 1e-3),
        ("roll_uf", "front axle roll [mrad]", 1e3),
        ("roll_s", "body roll [mrad]", 1e3),
        ("pitch_s", "body pitch [mrad]", 1e3),
    ]
    if abs(case.parameters.get("k_arb_f", 0.0)) > 0:
        panels[-1] = ("M_arb_f", "front anti-roll bar moment [kN m]", 1e-3)
    if "Fz_fl" not in ours:  # N axles: first and last axle, the bodies' roll, the coupling
        axles = sorted({int(n[3:-1]) for n in ours if n.startswith("Fz_")})
        bodies = [n[5:] for n in ours if n.startswith("roll_")]
        panels = [
            ("Fz_1l", "axle 1 left wheel force [kN]", 1e-3),
            (f"Fz_{axles[-1]}l", f"axle {axles[-1]} left wheel force [kN]", 1e-3),
            ("Fy_1", "axle 1 lateral force [kN]", 1e-3),
            *((f"roll_{b}", f"{b} roll [mrad]", 1e3) for b in bodies),
            ("M_coupling", "fifth-wheel roll moment [kN m]", 1e-3),
        ]
    panels = [p for p in panels if p[0] in ours]
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.1 * len(panels)), sharex=True)
    for ax, (key, label, scale) in zip(np.atleast_1d(axes), panels):
        ax.plot(distance, reference[key][window] * scale, lw=1.0, label="reference (Exudyn)")
        ax.plot(distance, ours[key][window] * scale, lw=0.8, ls="--", label="FMU")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    np.atleast_1d(axes)[0].set_title(f"{name}: first 200 m of the test section")
    np.atleast_1d(axes)[-1].set_xlabel("distance along the test section [m]")
    fig.tight_layout()
    path = out / f"{name}.png"
    save_figure_atomically(fig, path, dpi=100)
    plt.close(fig)
    return path


def _parts_vehicle_header(table: pd.DataFrame, fmu: Path) -> list[str]:
    """The first lines of a report on a vehicle built from parts: no published cells."""
    failed = table[~table.within & table.accepted]
    return [
        f"# Validation of {fmu.name} against the multibody reference",
        "",
        f"FMU sha256 `{file_sha256(fmu)}`; reference: {table.attrs['vehicle']}, Exudyn model"
        f" harness/reference/multibody_articulated.py, traces {table.attrs.get('traces', '')}."
        " The metrics are those of Tables D.1-D.8 per wheel station (a dual pair is one), the"
        " aggregates A1 and A4 per side summed over every axle at common road stations. **No"
        " published cells exist for this vehicle** (the dissertation's are of the two-axle"
        " truck): every limit is the floor: for tyre and first-power aggregate forces"
        f" {FLOOR_SHARE_OF_DLC['force']:.0%} of the reference DLC (in %) and"
        f" {FLOOR_MINIMUM['force']} % at least, for fourth-power aggregates"
        f" {FLOOR_SHARE_OF_DLC['A4']:.0%} of it and {FLOOR_MINIMUM['A4']} % at least, for the DLC"
        f" {FLOOR_MINIMUM['dlc']} % (docs/validation.md). Each cell: our metric (-); over: the"
        " cell's limit is given.",
        "",
        f"**{'PASS' if failed.empty else 'FAIL'}**: {int(table.accepted.sum())} metrics,"
        f" {len(failed)} over their limit.",
        "",
    ]


def write_report(table: pd.DataFrame, plots: dict, fmu: Path, out: Path) -> Path:
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    failed = table[~table.within & table.accepted]
    indicative = table[~table.within & ~table.accepted]
    lines = [
        f"# Validation of {fmu.name} against the multibody reference",
        "",
        f"FMU sha256 `{file_sha256(fmu)}`. Each cell: our metric (published Simulink against"
        " TruckSim value). Limit of a cell: the published value, but at least a floor: for tyre"
        f" and first-power aggregate forces {FLOOR_SHARE_OF_DLC['force']:.0%} of the reference"
        f" DLC (in %) and {FLOOR_MINIMUM['force']} % at least, for fourth-power aggregates"
        f" {FLOOR_SHARE_OF_DLC['A4']:.0%} of it and {FLOOR_MINIMUM['A4']} % at least, for the"
        f" DLC {FLOOR_MINIMUM['dlc']} % (docs/validation.md). Over: the cell's limit is given.",
        "",
        f"**{'PASS' if failed.empty else 'FAIL'}**: {int(table.accepted.sum())} metrics with"
        f" published cells, {len(failed)} over their limit. Fig. D.17 case (no published"
        f" values, indicative only): {len(indicative)} of"
        f" {int((~table.accepted).sum())} over the floor.",
        "",
    ]
    if table.attrs.get("vehicle"):
        lines = _parts_vehicle_header(table, fmu)
    lines += [f"Vehicle: {table.attrs.get('layout', '-')}.", ""]
    for note in table.attrs.get("skipped", []):
        lines += [f"Not run: case {note}.", ""]
    for name in ("D.1", "D.2", "D.3", "D.4", "D.5", "D.6", "D.7", "D.8"):
        part = table[table.table == name]
        if not part.empty:
            lines += [f"## Table {name}: {TITLES[name]}", "", _table_markdown(part)]
    eccentric = table[table.table == "Fig. D.17"]
    if not eccentric.empty:
        lines += [
            f"## {TITLES['Fig. D.17']}",
            "",
            "Indicative: the body rolls by about 12 deg here, beyond the small angles the"
            " 9-DoF model is derived for; the lightly loaded right tyres show it.",
            "",
            _table_markdown(eccentric),
        ]
    lines += ["## Traces", ""]
    for name, (time, ours, reference, case) in plots.items():
        path = _plot_case(name, time, ours, reference, case, figures)
        lines += [f"![{name}](figures/{path.name})", ""]
    markdown = "\n".join(lines) + "\n"
    report = out / "report.md"
    write_atomically(report, markdown)
    write_atomically(report.with_suffix(".html"), markdown_to_html(markdown, fmu.name))
    return report
