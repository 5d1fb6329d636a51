#!/usr/bin/env python3
"""Writes the box fibers of a muscle .prm to a fiber file, node for node and
in the order in which myocem makes them (fibers::BoxFiberCatalog: y fastest,
then z, then the compartment), and a copy of the .prm that reads them from
it (`Fibers/Geometry = file`).

    box_fibers_to_file.py IN.prm OUT.prm OUT_FIBERS.txt

The coordinates are computed with the same floating-point operations as the
catalog's and written with 17 digits, so that they read back bit for bit.
"""
import math
import os
import re
import sys


def entry(text, name, default=None):
    m = re.search(rf"^\s*set {re.escape(name)}\s*=\s*([^#\n]+)", text, re.M)
    if m is None:
        if default is None:
            sys.exit(f"box_fibers_to_file: no entry '{name}'")
        return default
    return m.group(1).strip()


def main(source, target, fibers):
    text = open(source).read()
    length = float(entry(text, "Length"))
    width = float(entry(text, "Width"))
    height = float(entry(text, "Height"))
    n_y = int(entry(text, "Fibers in y"))
    n_z = int(entry(text, "Fibers in z"))
    ds = float(entry(text, "Node spacing"))
    n_c = int(entry(text, "Compartments", "1"))
    junction = float(entry(text, "Junction position", "0.5"))
    fiber_type = int(entry(text, "Fiber type", "2"))
    piece = length / n_c
    elements = math.ceil(piece / ds - 1e-9)
    with open(fibers, "w") as out:
        out.write(f"# the box fibers of {os.path.basename(source)}\n")
        for c in range(n_c):
            for k in range(n_z):
                for j in range(n_y):
                    out.write(f"fiber type={fiber_type} junction={junction!r} compartment={c}\n")
                    y = (j + 0.5) * width / n_y
                    z = (k + 0.5) * height / n_z
                    for i in range(elements + 1):
                        x = c * piece + piece * i / elements
                        out.write(f"{x!r} {y!r} {z!r}\n")
    lines = text.splitlines(keepends=True)
    with open(target, "w") as out:
        for line in lines:
            out.write(line)
            if re.match(r"^\s*subsection Fibers\s*$", line):
                out.write("  set Geometry   = file\n")
                out.write(f"  set Fiber file = {os.path.basename(fibers)}\n")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
