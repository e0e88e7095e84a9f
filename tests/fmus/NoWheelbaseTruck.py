"""The contract's names, but no 'a' and 'b' (nor 'wheelbase'): the harness cannot align the
rear axle and must say so before any run."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial
from pythonfmu.variables import Real


class NoWheelbaseTruck(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.road_left = self.road_right = 0.0
        self.speed, self.crossfall = 22.2, 0.0
        for name in ("road_left", "road_right"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("speed", "crossfall"):
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
            )
        for name in ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr"):
            setattr(self, name, 30000.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact, start=3e4)
            )

    def do_step(self, current_time, step_size):
        return True
