"""A vehicle FMU that breaks the interface contract: no Fz_rr, and speed is an input."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial
from pythonfmu.variables import Real


class BrokenTruck(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.road_left = self.road_right = self.speed = 0.0
        self.crossfall = 0.0
        for name in ("road_left", "road_right", "speed"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.register_variable(
            Real("crossfall", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        )
        for name in ("Fz_fl", "Fz_fr", "Fz_rl"):
            setattr(self, name, 0.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact, start=0.0)
            )

    def do_step(self, current_time, step_size):
        return True
