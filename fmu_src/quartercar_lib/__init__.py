"""Physics of the QuarterCar FMU: four independent 2-DoF quarter cars on the truck's loads."""
