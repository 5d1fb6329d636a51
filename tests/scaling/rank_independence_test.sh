#!/usr/bin/env bash
# Rank-count independence of the whole chain mesh -> Laplace potential ->
# seeds -> fibers -> motor units -> coupled muscle with tendons
# (tests/regression/fusiform_ramp_reduced.prm): the potential is solved on
# a mesh spread over the ranks and every rank traces its block of the
# seeds through the other ranks' cells, so a fault in the exchange of ∇φ,
# in the order of the seeds or in the rounding of the nodes shows here.
# On 2, 3, 4 and 8 ranks (oversubscribed) every key of summary.json but the
# per-rank costs (max_rank_*) must equal the 1-rank run's to 1e-10
# (relative; 1e-14 absolute), and laplace_fibers.txt must be the same file.
#   rank_independence_test.sh MYOCEM SOURCE_DIR WORK_DIR MPIEXEC
set -euo pipefail
myocem=$1 source_dir=$2 work=$3 mpiexec=$4
prm=$source_dir/tests/regression/fusiform_ramp_reduced.prm
rm -rf "$work" && mkdir -p "$work"
for n in 1 2 3 4 8; do
  "$mpiexec" --allow-run-as-root --oversubscribe -np $n "$myocem" "$prm" -o "$work/ranks_$n" \
    > "$work/ranks_$n.log" 2>&1 || { cat "$work/ranks_$n.log"; exit 1; }
done
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
one = json.load(open(f"{work}/ranks_1/summary.json"))
failed = []
for n in (2, 3, 4, 8):
    other = json.load(open(f"{work}/ranks_{n}/summary.json"))
    if set(other) != set(one):
        failed.append(f"{n} ranks: other keys ({sorted(set(other) ^ set(one))})")
        continue
    worst, worst_key = 0.0, None
    for key, a in one.items():
        if key.startswith("max_rank_") or isinstance(a, (str, bool, list, dict)) or a is None:
            if not key.startswith("max_rank_") and other[key] != a:
                failed.append(f"{n} ranks: {key} is {other[key]!r}, on 1 rank {a!r}")
            continue
        d = abs(other[key] - a)
        rel = 0.0 if d <= 1e-14 else d / abs(a)
        if rel > worst:
            worst, worst_key = rel, key
    print(f"{n} ranks: largest relative difference from 1 rank {worst:.2e}" + (f" ({worst_key})" if worst_key else ""))
    if worst > 1e-10:
        failed.append(f"{n} ranks: {worst_key} differs from 1 rank by {worst:.2e}")
    if open(f"{work}/ranks_{n}/laplace_fibers.txt", "rb").read() != open(f"{work}/ranks_1/laplace_fibers.txt", "rb").read():
        failed.append(f"{n} ranks: laplace_fibers.txt differs from 1 rank's")
for f in failed:
    print("FAILED:", f)
sys.exit(1 if failed else 0)
PY
