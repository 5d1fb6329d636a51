"""Compares two ParaView time series of the same run point by point: the
same output times, the same points and, at each, every point array of the
reference within a tolerance of its range (HDF5 keeps single precision).
The cells of the two may be split differently (a VTU polyline is an XDMF
chain of segments), the points not; cell arrays are compared at the points
of their cell (HDF5 writes them so; every VTU cell has points of its own).

    pvpython compare_series.py REFERENCE TESTED [--tolerance 1e-5]
"""
import argparse
import sys

import numpy as np
from paraview import servermanager
from paraview.simple import CellDatatoPointData, MergeBlocks, OpenDataFile
from paraview.vtk.numpy_interface import dataset_adapter as dsa


def rows(source, time, names):
    """A row per point: its coordinates and its arrays."""
    merged = MergeBlocks(Input=source)
    merged.UpdatePipeline(time)
    data = dsa.WrapDataObject(servermanager.Fetch(merged))
    columns = [np.asarray(data.Points)[:, c] for c in range(3)]
    for name in names:
        values = np.asarray(data.PointData[name])
        columns += [values] if values.ndim == 1 else [values[:, c] for c in range(values.shape[1])]
    return np.column_stack(columns)


def farthest_match(a, b, scale):
    """The largest distance (max norm over the columns, each relative to its
    range) from a row of a to the nearest row of b: the points come in
    another order, and a body's corner points repeat with other cell values."""
    worst = 0.0
    for start in range(0, a.shape[0], 256):
        block = a[start:start + 256]
        distance = np.max(np.abs(block[:, None, :] - b[None, :, :]) / scale, axis=2)
        worst = max(worst, float(np.max(np.min(distance, axis=1))))
    return worst


parser = argparse.ArgumentParser()
parser.add_argument("reference")
parser.add_argument("tested")
parser.add_argument("--tolerance", type=float, default=1e-5)
args = parser.parse_args()
readers = [OpenDataFile(f) for f in (args.reference, args.tested)]
times = [list(r.TimestepValues) for r in readers]
if times[0] != times[1]:
    sys.exit(f"times differ: {times[0]} against {times[1]}")
reference, tested = (CellDatatoPointData(Input=r) for r in readers)
reference.UpdatePipeline(times[0][0])
names = sorted(reference.PointData.keys())
for time in times[0]:
    a, b = rows(reference, time, names), rows(tested, time, names)
    if a.shape != b.shape:
        sys.exit(f"t = {time}: {a.shape[0]} points against {b.shape[0]}")
    scale = np.maximum(np.max(np.abs(a), axis=0), 1e-30)
    worst = max(farthest_match(a, b, scale), farthest_match(b, a, scale))
    if worst > args.tolerance:
        sys.exit(f"t = {time}: a point has no match within {worst:.3g} of the ranges")
    print(f"t = {time} ms: {a.shape[0]} points, {len(names)} arrays agree within {worst:.2g} of their range")
