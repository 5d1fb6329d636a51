#!/usr/bin/env bash
# The weak-scaling family prm/scaling/weak_N.prm on N = 1, 2, 4, 8 ranks
# (oversubscribed): the per-rank costs that summary.json reports must not
# grow with the muscle. Every rank holds 16 fibers; its bytes of fiber and
# transfer data stay within 25 % from 1 to 8 ranks; it sends nothing on one
# rank, and from 4 to 8 ranks (every rank with its two neighbouring slabs, or
# at most that many) the bytes sent per step stay within 25 %, and so do the
# bytes of fiber geometry a rank holds during the set-up (its own fibers'
# neighbours: no rank makes the fibers of the whole muscle). The same with
# the fibers from a fiber file on 2, 4 and 8 ranks: the same twitch, and
# set-up geometry per rank that does not grow either.
#   weak_scaling_test.sh MYOCEM SOURCE_DIR WORK_DIR MPIEXEC
set -euo pipefail
myocem=$1 source_dir=$2 work=$3 mpiexec=$4
rm -rf "$work" && mkdir -p "$work"
for n in 1 2 4 8; do
  "$mpiexec" --allow-run-as-root --oversubscribe -np $n "$myocem" "$source_dir/prm/scaling/weak_$n.prm" \
    -o "$work/weak_$n" > "$work/weak_$n.log" 2>&1 || { cat "$work/weak_$n.log"; exit 1; }
done
# The same muscles with their fibers read from a fiber file (the box's
# fibers, node for node and in the box's order): the ranks read the file in
# shares and keep the records of their blocks and of the fibers near their
# cells, not a record per fiber of the muscle.
for n in 2 4 8; do
  python3 "$source_dir/tests/scaling/box_fibers_to_file.py" "$source_dir/prm/scaling/weak_$n.prm" \
    "$work/weak_file_$n.prm" "$work/weak_file_$n.txt"
  "$mpiexec" --allow-run-as-root --oversubscribe -np $n "$myocem" "$work/weak_file_$n.prm" \
    -o "$work/weak_file_$n" > "$work/weak_file_$n.log" 2>&1 || { cat "$work/weak_file_$n.log"; exit 1; }
done
python3 - "$work" "$source_dir" <<'PY'
import json, sys
work = sys.argv[1]
s = {n: json.load(open(f"{work}/weak_{n}/summary.json")) for n in (1, 2, 4, 8)}
for n, v in s.items():
    print(f"{n} ranks: {v['max_rank_fibers']:.0f} fibers, {v['max_rank_fiber_bytes']:.0f} B of fiber data, "
          f"{v['max_rank_exchange_bytes_per_step']:.0f} B sent per step, "
          f"{v['max_rank_setup_fiber_bytes']:.0f} B of fiber geometry at set-up, {v['dofs_3d']:.0f} dofs")
failed = []
if any(v["max_rank_fibers"] != 16 for v in s.values()):
    failed.append("a rank holds other than 16 fibers")
b = [v["max_rank_fiber_bytes"] for v in s.values()]
if max(b) > 1.25 * min(b):
    failed.append("the fiber bytes per rank grow with the muscle")
e = {n: v["max_rank_exchange_bytes_per_step"] for n, v in s.items()}
if e[1] != 0:
    failed.append("one rank sends bytes")
if not (0 < e[2] <= e[4]) or max(e[4], e[8]) > 1.25 * min(e[4], e[8]):
    failed.append("the bytes sent per step grow with the muscle")
g = {n: v["max_rank_setup_fiber_bytes"] for n, v in s.items()}
if max(g[4], g[8]) > 1.25 * min(g[4], g[8]):
    failed.append("the fiber geometry per rank at set-up grows with the muscle")
# All fibers' nodes at 24 B each (3 coordinates), from weak_8.prm: what
# every rank held before.
import re
prm = open(f"{sys.argv[2]}/prm/scaling/weak_8.prm").read()
entry = lambda name: float(re.search(rf"set {name}\s*=\s*([0-9.]+)", prm).group(1))
nodes = entry("Fibers in y") * entry("Fibers in z") * (round(entry("Length") / entry("Node spacing")) + 1)
if g[8] >= 24 * nodes:
    failed.append("a rank holds as much fiber geometry as the whole muscle has")
# Fibers from a file: the same twitch as from the box, and per-rank set-up
# geometry (the catalog's records among it) that stays within 25 % from 4
# to 8 ranks, as the box's does.
f = {n: json.load(open(f"{work}/weak_file_{n}/summary.json")) for n in (2, 4, 8)}
for n, v in f.items():
    print(f"{n} ranks, fiber file: {v['max_rank_fiber_bytes']:.0f} B of fiber data, "
          f"{v['max_rank_exchange_bytes_per_step']:.0f} B sent per step, "
          f"{v['max_rank_setup_fiber_bytes']:.0f} B of fiber geometry at set-up")
    for key in ("peak_nominal_stress_N_per_cm2", "max_rank_fiber_bytes", "max_rank_exchange_bytes_per_step"):
        a, b = v[key], s[n][key]
        if abs(a - b) > 1e-8 * max(abs(b), 1e-300):
            failed.append(f"{key} from the fiber file on {n} ranks is {a}, from the box {b}")
gf = {n: v["max_rank_setup_fiber_bytes"] for n, v in f.items()}
if max(gf[4], gf[8]) > 1.25 * min(gf[4], gf[8]):
    failed.append("the fiber geometry per rank at set-up from a fiber file grows with the muscle")
if failed:
    sys.exit("weak_scaling_test: " + "; ".join(failed))
PY
