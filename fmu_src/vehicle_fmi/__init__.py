"""The FMI face, parameters and exact stepping that every vehicle FMU of the project shares."""
