"""Right names, but its front left force turns NaN after half a second."""

from StaticTruck import StaticTruck


class NaNTruck(StaticTruck):
    def do_step(self, current_time, step_size):
        if current_time > 0.5:
            self.Fz_fl = float("nan")
        return True
