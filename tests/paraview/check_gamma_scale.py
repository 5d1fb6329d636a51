"""Checks that render_fig9.py coloured gamma on the range of the series: the
range it reports in its log must be 0 (or the smallest gamma, if negative)
to the largest gamma of every body_*.vtu of the run, read here from the
files themselves (myocem writes them as ASCII). A fixed 0-1 scale leaves the
body of a twitch (gamma about 0.1) white. Standard library only.

    python3 check_gamma_scale.py RUN_DIR PVBATCH_LOG
"""
import glob
import os
import re
import sys

ARRAY = re.compile(r'<DataArray[^>]*Name="gamma"[^>]*>([^<]*)</DataArray>')
REPORTED = re.compile(r"gamma coloured from (\S+) to (\S+)")


def main(run_dir, log):
    values = []
    for path in glob.glob(os.path.join(run_dir, "body_*.vtu")):
        with open(path) as f:
            for block in ARRAY.findall(f.read()):
                values.extend(float(x) for x in block.split())
    if not values:
        sys.exit("check_gamma_scale: no gamma in %s/body_*.vtu" % run_dir)
    with open(log) as f:
        m = REPORTED.search(f.read())
    if not m:
        sys.exit("check_gamma_scale: render_fig9.py did not report its gamma range")
    low, high = float(m.group(1)), float(m.group(2))
    expected = (min(0.0, min(values)), max(values))
    print("check_gamma_scale: coloured %g..%g, the series spans %g..%g" % (low, high, min(values), max(values)))
    if abs(low - expected[0]) > 1e-5 * max(1.0, abs(expected[0])) or abs(high - expected[1]) > 1e-5 * expected[1]:
        sys.exit("check_gamma_scale: the colour range is not that of the series")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
