"""Future Work 3: an N-axle vehicle (a tractor-semitrailer) beside the 4x2 truck."""
