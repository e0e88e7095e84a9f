"""The error metrics of Tables D.1-D.8, between a vehicle FMU and a reference trace.

Over the 1 km test section (front axle past the 50 m lead-in; rear axle over the same stations):
- D.1/D.5, tyre forces: average absolute error 100 mean_k |F_k - R_k| / R_k per tyre, over the
  reference samples (every 5 ms); samples where the reference tyre carries less than 1 kN
  (near lift-off) are left out, since the relative error has no meaning there.
- D.2/D.6 and D.3/D.7, aggregate forces: the same average absolute error of A1 = P_f + P_r and
  A4 = P_f^4 + P_r^4 per side, with front and rear forces taken at the same road stations
  (stations every 5 ms of travel; traces interpolated linearly in time).
- D.4/D.8, DLC: 100 (DLC - DLC_ref) / DLC_ref per tyre, signed as in the source.
"""

from __future__ import annotations

import numpy as np

from ..criteria import TYRES

MIN_REFERENCE_N = 1000.0


def average_absolute_error(values: np.ndarray, reference: np.ndarray) -> float:
    keep = reference >= MIN_REFERENCE_N
    return 100.0 * float(np.mean(np.abs(values[keep] - reference[keep]) / reference[keep]))


def section_traces(
    time_s: np.ndarray,
    traces: dict[str, np.ndarray],
    speed: float,
    wheelbase: float,
    lead_in: float,
    section: float,
    sample_s: float,
):
    """Per-tyre traces over the section, and front/rear pairs at common stations."""
    stations = np.arange(0.0, section + 1e-9, speed * sample_s)
    front_t = (stations + lead_in) / speed
    rear_t = front_t + wheelbase / speed
    at = {
        t: np.interp(front_t if t[0] == "f" else rear_t, time_s, traces[f"Fz_{t}"]) for t in TYRES
    }
    return at


def tyre_dlc(traces: dict[str, np.ndarray]) -> dict[str, float]:
    """DLC (std / mean) of each tyre's section trace."""
    return {t: float(np.std(traces[t]) / np.mean(traces[t])) for t in TYRES}


def metrics(a: dict[str, np.ndarray], r: dict[str, np.ndarray]) -> dict[str, float]:
    """All Table D metrics of the FMU's section traces a against the reference's r [%]."""
    out = {}
    dlc, dlc_ref = tyre_dlc(a), tyre_dlc(r)
    for tyre in TYRES:
        out[f"force_{tyre}"] = average_absolute_error(a[tyre], r[tyre])
        out[f"dlc_{tyre}"] = 100.0 * (dlc[tyre] - dlc_ref[tyre]) / dlc_ref[tyre]
    for side in "lr":
        for power in (1, 4):
            ours_a = a[f"f{side}"] ** power + a[f"r{side}"] ** power
            ref_a = r[f"f{side}"] ** power + r[f"r{side}"] ** power
            keep = (r[f"f{side}"] >= MIN_REFERENCE_N) & (r[f"r{side}"] >= MIN_REFERENCE_N)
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
