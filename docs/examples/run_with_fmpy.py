"""Drive Truck9DoF with fmpy: 1 s at 80 km/h on a 2 % crossfall, a 10 mm step under the left wheels.

Run: python docs/examples/run_with_fmpy.py build/Truck9DoF.fmu
"""

import sys

import numpy as np
from fmpy import simulate_fmu

fmu_path = sys.argv[1] if len(sys.argv) > 1 else "build/Truck9DoF.fmu"
step = 5e-4
time = np.arange(0.0, 1.0 + step, step)
# Every input (fmpy warns of one missing); the geometry stays 0.
inputs = ("road_left", "road_right", "road_crossfall", "road_curvature")
road = np.zeros(len(time), dtype=[("time", float), *((name, float) for name in inputs)])
road["time"] = time
road["road_left"] = np.where(time >= 0.1, 0.01, 0.0)

result = simulate_fmu(
    fmu_path,
    stop_time=1.0,
    step_size=step,
    output_interval=step,  # fmpy steps at the output interval, not at step_size
    input=road,
    start_values={"speed": 80 / 3.6, "crossfall": 0.02},
    output=["Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr", "roll_s"],
)
last = result[-1]
print(
    "t = 1.0 s, Fz_fl, Fz_fr, Fz_rl, Fz_rr [N]:",
    " ".join(f"{last[n]:.1f}" for n in ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")),
)
