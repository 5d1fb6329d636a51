#!/usr/bin/env python3
"""The two EMG sources of doc/emg.md side by side: runs a reduced cuboid
(6 x 1 x 1 cm, 8 x 8 fibers, 2 mm fat, one twitch, 8 ms) with line sources
and with the bidomain source on volume-conductor meshes of 2, 1 and 0.5 mm,
and prints a Markdown table of the error of the monopolar and single
differential signals of a row of electrodes along the fibers (relative L2
over time and channels) against a denser tissue: 16 x 16 fibers, line
sources, 0.5 mm, with the seconds per solve.

    scripts/compare_emg_sources.py MYOCEM WORKDIR [--ranks N]
"""
import argparse
import csv
import math
import os
import re
import subprocess

PRM = """set Study type = fibers
subsection Stimulus
  set Amplitude      = 150
  set Pulse duration = 0.5
end
subsection Fibers
  set Length          = 6
  set Width           = 1
  set Height          = 1
  set Fibers in y     = {n}
  set Fibers in z     = {n}
  set Node spacing    = 0.02
  set Probe positions = 0.55, 0.6
end
subsection Time stepping
  set End time = 8
end
subsection Output
  set Output interval = 0
end
subsection EMG
  set Output interval      = 0.25
  set Skin output interval = 0
  set Source               = {source}
  set Fat layer thickness  = 0.2
  set Cell size            = {h}
  set Solver tolerance     = 1e-10
  subsection Electrodes
    set Rows    = 9
    set Columns = 1
    set Spacing = 0.5
  end
end
"""


def signals(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    names = [n for n in rows[0] if n != "time_ms"]
    return {n: [float(r[n]) for r in rows] for n in names}


def error(a, b, kind):
    num = den = 0.0
    for n in a:
        if n.startswith(kind + "_"):
            num += sum((x - y) ** 2 for x, y in zip(a[n], b[n]))
            den += sum(y * y for y in b[n])
    return math.sqrt(num / den)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("myocem")
    p.add_argument("workdir")
    p.add_argument("--ranks", type=int, default=1)
    a = p.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    runs = {}
    cases = [("line sources", "0.05", 16)] + [(s, h, 8) for s in ("line sources", "bidomain")
                                               for h in ("0.2", "0.1", "0.05")]
    for source, h, n in cases:
            name = "%s_%s_%d" % (source.split()[0], h, n)
            prm = os.path.join(a.workdir, name + ".prm")
            with open(prm, "w") as f:
                f.write(PRM.format(source=source, h=h, n=n))
            cmd = [a.myocem, prm, "-o", os.path.join(a.workdir, name)]
            if a.ranks > 1:
                cmd = ["mpirun", "--oversubscribe", "-np", str(a.ranks)] + cmd
            run = subprocess.run(cmd, capture_output=True, text=True)
            if run.returncode not in (0, 3):  # 3: a figure such as the conduction velocity not measured
                raise SystemExit("%s failed:\n%s" % (" ".join(cmd), run.stderr))
            log = run.stdout
            seconds = float(re.search(r"EMG: \d+ solves, ([0-9.e-]+) s each", log).group(1))
            unknowns = int(re.search(r"cells, (\d+) unknowns", log).group(1))
            runs[(source, h, n)] = (signals(os.path.join(a.workdir, name, "emg.csv")), seconds, unknowns)
    reference = runs[("line sources", "0.05", 16)][0]
    print("| source | fibers | cell size (mm) | unknowns | s per solve | error monopolar | error single differential |")
    print("|---|---|---|---|---|---|---|")
    for (source, h, n), (s, seconds, unknowns) in runs.items():
        print("| %s | %d x %d | %g | %d | %.3f | %.2f %% | %.2f %% |" % (source, n, n, float(h) * 10, unknowns, seconds,
                                                          100 * error(s, reference, "mono"),
                                                          100 * error(s, reference, "sd")))


if __name__ == "__main__":
    main()
