"""Test helpers shared by several test modules."""

from __future__ import annotations

import numpy as np
import pandas as pd
from conftest import ROOT

SPEED_80 = 80 / 3.6
STEP_80 = 0.01 / SPEED_80  # one 10 mm road sample per step at 80 km/h


def appendix_e(table: str) -> pd.DataFrame:
    """Published values of one Appendix E table, long form."""
    data = pd.read_csv(ROOT / "reference_data" / "appendix_e.csv")
    return data[data["table"] == table]


def flat_road(seconds: float, step_s: float = STEP_80) -> tuple[np.ndarray, np.ndarray]:
    n = int(round(seconds / step_s))
    return np.zeros(n), np.zeros(n)


def run_harness(*args: str, timeout: float = 1800):
    """`python -m harness ARGS` from the project root, output captured."""
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "harness", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
    )
