"""Drive Truck9DoF under OSP libcosim (PyPI libcosimpy): a 10 mm step under the left wheels.

Run: python docs/examples/run_with_libcosim.py build/Truck9DoF.fmu
"""

import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

fmu_path = sys.argv[1] if len(sys.argv) > 1 else "build/Truck9DoF.fmu"
log_output_level(CosimLogLevel.WARNING)

step_ns = 500_000  # 0.5 ms
execution = CosimExecution.from_step_size(step_size=step_ns)
truck = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu_path, instance_name="truck"))
refs = {v.name.decode(): v.reference for v in execution.slave_variables(truck)}
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
override = CosimManipulator.create_override()
execution.add_manipulator(override)

execution.real_initial_value(truck, refs["crossfall"], 0.02)
execution.step(200)  # 0.1 s on a level road
override.slave_real_values(truck, [refs["road_left"]], [0.01])
execution.step(1800)  # then 0.9 s with the left wheels 10 mm higher
forces = observer.last_real_values(truck, [refs[n] for n in ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")])
print("t = 1.0 s, Fz_fl, Fz_fr, Fz_rl, Fz_rr [N]:", " ".join(f"{f:.1f}" for f in forces))
