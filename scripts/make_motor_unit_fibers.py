#!/usr/bin/env python3
"""Writes the fibers of one motor unit in myocem's fiber file format
(doc/fibers.md): N straight fibers along x through a box of length L,
spread over a circular territory of radius R around (y0, z0) on a sunflower
(Vogel) spiral, so that they cover it evenly, each with its neuromuscular
junction scattered uniformly within +-S around the middle (a deterministic
sequence: the file is the same every time).

    scripts/make_motor_unit_fibers.py OUT [--fibers N] [--length L] [--spacing DS]
        [--centre Y0 Z0] [--radius R] [--scatter S] [--motor-unit K]

Lengths in cm. prm/emg/motor_unit_fibers.txt was written with the defaults.
"""
import argparse
import math


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--fibers", type=int, default=15)
    p.add_argument("--length", type=float, default=12.0)
    p.add_argument("--spacing", type=float, default=0.02)
    p.add_argument("--centre", type=float, nargs=2, default=[1.0, 1.4])
    p.add_argument("--radius", type=float, default=0.4)
    p.add_argument("--scatter", type=float, default=0.3)
    p.add_argument("--motor-unit", type=int, default=1)
    a = p.parse_args()
    if a.fibers < 1 or a.length <= 0 or a.spacing <= 0 or a.radius < 0 or a.scatter < 0:
        p.error("fibers must be >= 1, length and spacing > 0, radius and scatter >= 0")
    if a.scatter >= a.length / 2:
        p.error("the junctions' scatter must stay inside the fiber")
    nodes = int(round(a.length / a.spacing))
    golden = math.pi * (3 - math.sqrt(5))
    with open(a.out, "w") as f:
        f.write("# %d fibers of motor unit %d, written by scripts/make_motor_unit_fibers.py\n"
                % (a.fibers, a.motor_unit))
        f.write("# territory: radius %g cm around y = %g, z = %g cm; junctions within +-%g cm of the middle\n"
                % (a.radius, a.centre[0], a.centre[1], a.scatter))
        for i in range(a.fibers):
            r = a.radius * math.sqrt((i + 0.5) / a.fibers)
            y = a.centre[0] + r * math.cos(i * golden)
            z = a.centre[1] + r * math.sin(i * golden)
            # A low-discrepancy scatter of the junctions: the golden-ratio sequence.
            u = math.fmod((i + 1) * (math.sqrt(5) - 1) / 2, 1.0)
            junction = 0.5 + (2 * u - 1) * a.scatter / a.length
            f.write("fiber type=2 junction=%.6f motor_unit=%d\n" % (junction, a.motor_unit))
            for k in range(nodes + 1):
                f.write("%.6g %.6f %.6f\n" % (k * a.length / nodes, y, z))


if __name__ == "__main__":
    main()
