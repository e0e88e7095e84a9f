"""Physics of the PitchPlane FMU: one pitch-plane half-car per wheel path on the truck's loads."""
