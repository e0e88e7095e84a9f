"""The statics table of a shipped vehicle: axle loads, fifth-wheel load and the left/right load
transfer of every axle at 0, 2 and 5 % crossfall (docs/semitrailer.md, section 8).

Usage: python -m multiaxle_lib.statics [tractor_semitrailer ...]   (run from fmu_src/)
"""

from __future__ import annotations

import sys
from collections.abc import Mapping

from .model import vehicle_equations
from .vehicle import vehicle_file

CROSSFALLS = (0.0, 0.02, 0.05)


def statics(name: str, values: Mapping[str, float] | None = None, crossfalls=CROSSFALLS) -> dict:
    """{crossfall: (left loads, right loads) [N] per axle}, the fifth-wheel load [N], weight."""
    vehicle = vehicle_file(name)
    base = dict(vehicle.defaults, **(values or {}))
    loads = {}
    coupling = None
    for crossfall in crossfalls:
        eq = vehicle_equations(vehicle, dict(base, crossfall=crossfall))
        fz = eq.static_wheel_loads()
        loads[crossfall] = (fz[0::2], fz[1::2])
        coupling = eq.coupling_load
    parts = vehicle.parts(base)
    mass = sum(b.m for b in parts.bodies) + sum(a.m for a in parts.axles)
    return {"loads": loads, "coupling": coupling, "weight": mass * parts.g, "parts": parts}


def markdown(name: str) -> str:
    """The table as docs/semitrailer.md shows it."""
    result = statics(name)
    parts, loads = result["parts"], result["loads"]
    lines = [
        f"**{parts.name}** (`vehicles/{name}.toml`): weight {result['weight'] / 1e3:.2f} kN"
        f" ({result['weight'] / parts.g / 1e3:.2f} t)"
        + (
            f", fifth-wheel load {result['coupling'] / 1e3:.2f} kN"
            f" ({result['coupling'] / parts.g / 1e3:.2f} t)"
            if result["coupling"] is not None
            else ""
        ),
        "",
        "| axle | x [m] | load 0 % [kN] | "
        + " | ".join(f"L-R {100 * c:g} % [kN] (% of axle load)" for c in CROSSFALLS)
        + " |",
        "|---|---|---|" + "---|" * len(CROSSFALLS),
    ]
    left0, right0 = loads[0.0]
    for i, axle in enumerate(parts.axles):
        cells = [f"{axle.index}", f"{axle.x:.2f}", f"{(left0[i] + right0[i]) / 1e3:.2f}"]
        for c in CROSSFALLS:
            left, right = loads[c]
            transfer = left[i] - right[i]
            cells.append(f"{transfer / 1e3:+.2f} ({100 * transfer / (left[i] + right[i]):+.2f})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    names = (argv if argv is not None else sys.argv[1:]) or [
        "tractor_semitrailer",
        "tractor4x2_semitrailer",
    ]
    print("\n\n".join(markdown(n) for n in names))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
