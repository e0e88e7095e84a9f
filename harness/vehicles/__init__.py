"""The vehicle FMUs: the contract, vehicle layouts and files, loading and driving one."""
