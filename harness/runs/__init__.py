"""Runs: one run and its criteria, many in parallel, the checked run store."""
