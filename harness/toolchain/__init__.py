"""Toolchain export: the road as an FMU, SSP packages and their runs in other hosts."""
