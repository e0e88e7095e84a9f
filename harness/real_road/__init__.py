"""`python -m harness real-road`: a vehicle FMU over a real road given as an OpenCRG file.

The road's surface gives the two wheel paths' heights, its reference line and banking the
curvature and crossfall along the road; the vehicle takes all four (road_left/right,
road_crossfall, road_curvature). Without --road the project's own demo road (an ISO 8608
surface along a plan with two curves and superelevation) is written as CRG first and read back
through the same library. docs/real_road.md explains the outputs and the default run.

Modules: `road` (the CRG in: demo road, stations, what was read), `limits` (the speed the
road's curves allow, and wheels that leave the road), `results` (the criteria row, the traces,
the steady pieces of the road), `figure`, `report`, `command` (the CLI).
"""
