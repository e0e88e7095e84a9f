"""Right names, nonsense physics: the static tyre loads whatever the road does."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial
from pythonfmu.variables import Real

STATIC = {"Fz_fl": 30615.6, "Fz_fr": 30615.6, "Fz_rl": 39064.8, "Fz_rr": 39064.8}
DIAGNOSTICS = ("roll_s", "pitch_s", "roll_uf", "roll_ur", "Fy_f", "Fy_r", "M_arb_f", "M_arb_r")
PARAMETERS = {
    "speed": 22.2,
    "crossfall": 0.0,
    "k_arb_f": 0.0,
    "k_arb_r": 0.0,
    "eccentricity": 0.0,
    "a": 1.95,
    "b": 1.55,
}


class StaticTruck(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.road_left = self.road_right = 0.0
        for name in ("road_left", "road_right"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name, value in PARAMETERS.items():
            setattr(self, name, value)
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
            )
        for name, value in {**STATIC, **{d: 0.0 for d in DIAGNOSTICS}}.items():
            setattr(self, name, value)
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact, start=value)
            )

    def do_step(self, current_time, step_size):
        return True
