"""Road-damage harness: roads, vehicle FMUs through fmpy, damage criteria, validation."""
