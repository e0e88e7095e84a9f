"""Right names, a vehicle of after issue 15: it takes road_crossfall and road_curvature, and its
tyre forces are the static loads plus fixed multiples of the inputs held over the last step, so
that a host that feeds it the wrong value, or the right one a step late, is seen in the forces."""

from pythonfmu import Fmi2Causality
from pythonfmu.variables import Real
from StaticTruck import STATIC, StaticTruck

#: N per unit of each input, on the left wheels (the right ones get the opposite).
GAINS = {"road_left": 1e6, "road_right": -1e6, "road_crossfall": 1e5, "road_curvature": 1e6}


class GeometryTruck(StaticTruck):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.road_crossfall = self.road_curvature = 0.0
        for name in ("road_crossfall", "road_curvature"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))

    def do_step(self, current_time, step_size):
        shift = sum(gain * getattr(self, name) for name, gain in GAINS.items())
        for name, load in STATIC.items():
            setattr(self, name, load + (shift if name.endswith("l") else -shift))
        return True
