"""The error metrics of Tables D.1-D.8, between a vehicle FMU and a reference trace.

Over the 1 km test section (front axle past the 50 m lead-in; rear axle over the same stations):
- D.1/D.5, tyre forces: average absolute error 100 mean_k |F_k - R_k| / R_k per tyre, over the
  reference samples (every 5 ms); samples where the reference tyre carries less than 1 kN
  (near lift-off) are left out, since the relative error has no meaning there.
- D.2/D.6 and D.3/D.7, aggregate forces: the same average absolute error of A1 = P_f + P_r and
  A4 = P_f^4 + P_r^4 per side, with front and rear forces taken at the same road stations
  (stations every 5 ms of travel; traces interpolated linearly in time).
- D.4/D.8, DLC: 100 (DLC - DLC_ref) / DLC_ref per tyre, signed as in the source.

A vehicle with N axles (wheel labels 1l, 1r, ..., Nl, Nr; a dual pair is one wheel station) has
the same metrics per wheel, and A1, A4 per side summed over all its axles, each axle read at the
same road stations (at its own delay x_i / V behind the first); for two axles (fl, fr, rl, rr)
these are the expressions above, number for number.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..runs.criteria import TYRES

MIN_REFERENCE_N = 1000.0


def average_absolute_error(values: np.ndarray, reference: np.ndarray) -> float:
    keep = reference >= MIN_REFERENCE_N
    return 100.0 * float(np.mean(np.abs(values[keep] - reference[keep]) / reference[keep]))


def wheel_stations(labels, axle_x) -> dict[str, float]:
    """label -> station of its axle behind the first [m]; labels left then right per axle."""
    return {label: float(axle_x[index // 2]) for index, label in enumerate(labels)}


def section_traces(
    time_s: np.ndarray,
    traces: dict[str, np.ndarray],
    speed: float,
    wheelbase: float | Mapping[str, float],
    lead_in: float,
    section: float,
    sample_s: float,
):
    """Per-wheel traces over the section, every axle at the same road stations.

    wheelbase: the two-axle truck's (wheels fl, fr, rl, rr), or per wheel label the station of
    its axle behind the first (wheel_stations)."""
    if not isinstance(wheelbase, Mapping):
        wheelbase = {t: 0.0 if t[0] == "f" else wheelbase for t in TYRES}
    stations = np.arange(0.0, section + 1e-9, speed * sample_s)
    front_t = (stations + lead_in) / speed
    at = {}
    for label, x in wheelbase.items():
        wheel_t = front_t if x == 0.0 else front_t + x / speed
        at[label] = np.interp(wheel_t, time_s, traces[f"Fz_{label}"])
    return at


def tyre_dlc(traces: dict[str, np.ndarray]) -> dict[str, float]:
    """DLC (std / mean) of each wheel's section trace."""
    return {t: float(np.std(traces[t]) / np.mean(traces[t])) for t in traces}


def side_wheels(labels, side: str) -> list[str]:
    """The wheels of one side ('l' or 'r'), front to rear."""
    return [label for label in labels if label[-1] == side]


def metrics(a: dict[str, np.ndarray], r: dict[str, np.ndarray]) -> dict[str, float]:
    """All Table D metrics of the FMU's section traces a against the reference's r [%]."""
    out = {}
    dlc, dlc_ref = tyre_dlc(a), tyre_dlc(r)
    for tyre in r:
        out[f"force_{tyre}"] = average_absolute_error(a[tyre], r[tyre])
        out[f"dlc_{tyre}"] = 100.0 * (dlc[tyre] - dlc_ref[tyre]) / dlc_ref[tyre]
    for side in "lr":
        wheels = side_wheels(r, side)
        for power in (1, 4):
            ours_a, ref_a = a[wheels[0]] ** power, r[wheels[0]] ** power
            keep = r[wheels[0]] >= MIN_REFERENCE_N
            for wheel in wheels[1:]:
                ours_a = ours_a + a[wheel] ** power
                ref_a = ref_a + r[wheel] ** power
                keep = keep & (r[wheel] >= MIN_REFERENCE_N)
            out[f"A{power}_{side}"] = 100.0 * float(
                np.mean(np.abs(ours_a[keep] - ref_a[keep]) / ref_a[keep])
            )
    return out


#: metric -> (Appendix D table of the flat cases, of the crossfall cases, row label there)
ROWS = {
    "force_fl": ("D.1", "D.5", "Front left tyre"),
    "force_fr": ("D.1", "D.5", "Front right tyre"),
    "force_rl": ("D.1", "D.5", "Rear left tyre"),
    "force_rr": ("D.1", "D.5", "Rear right tyre"),
    "A1_l": ("D.2", "D.6", "Left side"),
    "A1_r": ("D.2", "D.6", "Right side"),
    "A4_l": ("D.3", "D.7", "Left side"),
    "A4_r": ("D.3", "D.7", "Right side"),
    "dlc_fl": ("D.4", "D.8", "Front left tyre"),
    "dlc_fr": ("D.4", "D.8", "Front right tyre"),
    "dlc_rl": ("D.4", "D.8", "Rear left tyre"),
    "dlc_rr": ("D.4", "D.8", "Rear right tyre"),
}
KIND_TABLES = {
    "force": ("D.1", "D.5"),
    "A1": ("D.2", "D.6"),
    "A4": ("D.3", "D.7"),
    "dlc": ("D.4", "D.8"),
}


def metric_row(metric: str) -> tuple[str, str, str]:
    """(flat-case table, crossfall table, row label) of any metric, N-axle wheels included."""
    if metric in ROWS:
        return ROWS[metric]
    kind, key = metric.split("_", 1)
    side = "left" if key[-1] == "l" else "right"
    label = f"{side.capitalize()} side" if len(key) == 1 else f"Axle {key[:-1]} {side} wheel"
    return (*KIND_TABLES[kind], label)
