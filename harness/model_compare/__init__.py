"""`python -m harness compare`: vehicle FMUs side by side on one grid, against a baseline."""
