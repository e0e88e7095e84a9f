"""Physics of the Truck9DoF FMU: parameters, equations of motion, time stepping."""
