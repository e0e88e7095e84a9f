"""The contract's names, and an FMI call that fails after 0.2 s: which one, the parameter
`failing_call` says (1 getReal, 2 setReal, 3 doStep raising, i.e. fmi2Error)."""

from pythonfmu import Fmi2Causality, Fmi2Variability
from pythonfmu.variables import Real
from StaticTruck import StaticTruck


class FlakyTruck(StaticTruck):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.failing_call = 0.0
        self.time = 0.0
        self.register_variable(
            Real(
                "failing_call", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed
            )
        )

    def _fails(self, call: int) -> None:
        if self.time > 0.2 and self.failing_call == call:
            raise RuntimeError(f"call {call} fails at t = {self.time:.3f} s")

    def get_real(self, vrs):
        self._fails(1)
        return super().get_real(vrs)

    def set_real(self, vrs, values):
        self._fails(2)
        super().set_real(vrs, values)

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        self._fails(3)
        self.Fz_fl += 1.0  # a force that changes: stale values would show
        return True
