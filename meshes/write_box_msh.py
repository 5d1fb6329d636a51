#!/usr/bin/env python3
"""Writes a structured hexahedral box mesh in Gmsh's MSH 2.2 ASCII format.

    meshes/write_box_msh.py L W H NX NY NZ OUT.msh [FIBER_ANGLE_DEG]

With FIBER_ANGLE_DEG the file also holds the fiber direction per hexahedron,
the $ElementData view "fiber_direction": a0 = (cos t, sin t, 0) with
t = FIBER_ANGLE_DEG (i + 1/2) / NX in the i-th layer of elements along x, a
fiber that turns gradually in the x-y plane (`Geometry/Fiber direction
source = mesh field`).

Coordinates in cm. Physical tags: volume 1; surfaces 1 (x = 0, start face),
2 (x = L, end face), 3 (y = 0), 4 (y = W), 5 (z = 0), 6 (z = H): the boundary
ids that deal.II's GridIn gives the faces. Gmsh itself writes the same
format (File > Export, version 2 ASCII) for meshes of real muscles.
"""
import math
import sys


def main(argv):
    L, W, H = (float(v) for v in argv[1:4])
    nx, ny, nz = (int(v) for v in argv[4:7])
    out = argv[7]
    angle = float(argv[8]) if len(argv) > 8 else None

    def node(i, j, k):
        return 1 + i + (nx + 1) * (j + (ny + 1) * k)

    nodes = []
    for k in range(nz + 1):
        for j in range(ny + 1):
            for i in range(nx + 1):
                nodes.append((node(i, j, k), L * i / nx, W * j / ny, H * k / nz))
    elements = []
    # Boundary quadrilaterals (type 3), counter-clockwise seen from outside.
    for j in range(ny):
        for k in range(nz):
            elements.append((3, 1, [node(0, j, k), node(0, j, k + 1), node(0, j + 1, k + 1), node(0, j + 1, k)]))
            elements.append((3, 2, [node(nx, j, k), node(nx, j + 1, k), node(nx, j + 1, k + 1), node(nx, j, k + 1)]))
    for i in range(nx):
        for k in range(nz):
            elements.append((3, 3, [node(i, 0, k), node(i + 1, 0, k), node(i + 1, 0, k + 1), node(i, 0, k + 1)]))
            elements.append((3, 4, [node(i, ny, k), node(i, ny, k + 1), node(i + 1, ny, k + 1), node(i + 1, ny, k)]))
    for i in range(nx):
        for j in range(ny):
            elements.append((3, 5, [node(i, j, 0), node(i, j + 1, 0), node(i + 1, j + 1, 0), node(i + 1, j, 0)]))
            elements.append((3, 6, [node(i, j, nz), node(i + 1, j, nz), node(i + 1, j + 1, nz), node(i, j + 1, nz)]))
    # Hexahedra (type 5) in Gmsh's node order.
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                elements.append((5, 1, [node(i, j, k), node(i + 1, j, k), node(i + 1, j + 1, k), node(i, j + 1, k),
                                        node(i, j, k + 1), node(i + 1, j, k + 1), node(i + 1, j + 1, k + 1),
                                        node(i, j + 1, k + 1)]))
    with open(out, "w") as f:
        f.write("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n%d\n" % len(nodes))
        for n, x, y, z in nodes:
            f.write("%d %.17g %.17g %.17g\n" % (n, x, y, z))
        f.write("$EndNodes\n$Elements\n%d\n" % len(elements))
        for e, (kind, tag, conn) in enumerate(elements, start=1):
            f.write("%d %d 2 %d %d %s\n" % (e, kind, tag, tag, " ".join(str(c) for c in conn)))
        f.write("$EndElements\n")
        if angle is not None:
            hexes = [(e, conn) for e, (kind, tag, conn) in enumerate(elements, start=1) if kind == 5]
            f.write('$ElementData\n1\n"fiber_direction"\n1\n0.0\n3\n0\n3\n%d\n' % len(hexes))
            for e, conn in hexes:
                i = (conn[0] - 1) % (nx + 1)  # the layer along x of its first node
                t = math.radians(angle) * (i + 0.5) / nx
                f.write("%d %.17g %.17g 0\n" % (e, math.cos(t), math.sin(t)))
            f.write("$EndElementData\n")


if __name__ == "__main__":
    if len(sys.argv) not in (8, 9):
        sys.exit(__doc__)
    main(sys.argv)
