#!/usr/bin/env bash
# The quickstart as a newcomer meets it: prm/quickstart.prm on 2 MPI ranks
# must finish (exit 0, no null in summary.json) and write every file that
# scripts/quickstart.sh lists; ParaView (pvbatch, if present) must open
# body.pvd and fibers.pvd and render the Fig. 9-like view from them.
#   quickstart_test.sh MYOCEM SOURCE_DIR WORK_DIR MPIEXEC
set -euo pipefail
myocem=$1 source_dir=$2 work=$3 mpiexec=$4
rm -rf "$work" && mkdir -p "$work"
"$mpiexec" --allow-run-as-root --oversubscribe -np 2 "$myocem" "$source_dir/prm/quickstart.prm" -o "$work/run" \
  > "$work/run.log" 2>&1 || { cat "$work/run.log"; exit 1; }
for f in summary.json timeseries.csv nominal_stress.png body.pvd fibers.pvd used_parameters.prm; do
  [ -s "$work/run/$f" ] || { echo "quickstart_test: $f is missing"; exit 1; }
done
if grep -q null "$work/run/summary.json"; then
  echo "quickstart_test: a figure is missing"; cat "$work/run/summary.json"; exit 1
fi
# The series has every output time of the run: End time / Output interval
# + 1 entries, both read from the prm.
value_of() { sed -n "s/^ *set $1 *= *\([0-9.eE+-]*\).*/\1/p" "$source_dir/prm/quickstart.prm" | head -1; }
outputs=$(python3 -c "print(round($(value_of 'End time') / $(value_of 'Output interval')) + 1)")
for series in body fibers; do
  [ "$(grep -c '<DataSet' "$work/run/$series.pvd")" = "$outputs" ] ||
    { echo "quickstart_test: $series.pvd has not the $outputs output times of the run"; exit 1; }
done
if command -v pvbatch > /dev/null && command -v Xvfb > /dev/null; then
  source "$source_dir/tests/paraview/private_display.sh"
  start_private_display "$work/xvfb.log"
  pvbatch "$source_dir/scripts/render_fig9.py" "$work/run" --time 10 --size 1200 600 \
    --output "$work/fig9_10ms.png" > "$work/pvbatch.log" 2>&1 || { cat "$work/pvbatch.log"; exit 1; }
  python3 "$source_dir/tests/paraview/check_png.py" "$work/fig9_10ms.png" 1200 600
  python3 "$source_dir/tests/paraview/check_gamma_scale.py" "$work/run" "$work/pvbatch.log"
fi
echo "quickstart_test: passed"
