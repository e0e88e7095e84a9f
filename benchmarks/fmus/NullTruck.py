"""An FMU with Truck9DoF's interface and no model: the FMI-call baseline for benchmarks."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial
from pythonfmu.variables import Real

OUTPUTS = (
    "Fz_fl",
    "Fz_fr",
    "Fz_rl",
    "Fz_rr",
    "roll_s",
    "pitch_s",
    "roll_uf",
    "roll_ur",
    "Fy_f",
    "Fy_r",
    "M_arb_f",
    "M_arb_r",
    "liftoff_time",
)


class NullTruck(Fmi2Slave):
    """Copies nothing, computes nothing: do_step returns at once."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.road_left = 0.0
        self.road_right = 0.0
        self.speed = 80 / 3.6
        self.crossfall = 0.0
        self.wheelbase = 3.5  # the axle layout the harness reads (docs/harness.md, "Vehicles")
        for name in ("road_left", "road_right"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("speed", "crossfall", "wheelbase"):
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
            )
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact, start=0.0)
            )

    def do_step(self, current_time, step_size):
        return True
