"""Short demo drive: Truck9DoF over a 20 mm bump under the left wheels on a 2 % crossfall.

It prints the four tyre forces along the way, so that a new user sees the FMU work end to end.
"""

from __future__ import annotations

import argparse

import numpy as np

from ..cli_common import add_fmu_argument, existing_fmu
from .fmu_runner import FmuRunner, communication_step


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_fmu_argument(parser)
    parser.add_argument("--crossfall", type=float, default=0.02, help="crossfall [1], 0.02 = 2 %%")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    runner = FmuRunner(existing_fmu(args.fmu))
    speed = 80 / 3.6
    spacing = 0.01
    x = np.arange(0.0, 60.0, spacing)
    bump = np.where((x > 20.0) & (x < 20.5), 0.02 * np.sin(np.pi * (x - 20.0) / 0.5) ** 2, 0.0)
    result = runner.drive(
        bump, np.zeros_like(x), communication_step(spacing, speed), speed, args.crossfall
    )
    labels = runner.layout.labels
    print(f"{args.fmu.name} (sha256 {runner.sha256[:12]}), 80 km/h, crossfall {args.crossfall:.1%}")
    print(f"{'x [m]':>8} " + " ".join(f"{'Fz_' + t:>9}" for t in labels) + "  [N]")
    for i in range(0, len(x) + 1, 250):
        forces = [result.forces[t][i] for t in labels]
        print(f"{i * spacing:8.1f} " + " ".join(f"{f:9.0f}" for f in forces))
    return 0
