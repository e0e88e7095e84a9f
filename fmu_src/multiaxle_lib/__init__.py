"""Vehicles built from parts (bodies, fifth wheel, axles, axle groups), described by TOML
parameter files in vehicles/: the TractorSemitrailer FMU family (docs/semitrailer.md)."""
