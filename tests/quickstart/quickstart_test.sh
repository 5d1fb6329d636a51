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
# The series has every output time of the run (every 2 ms of 200 ms).
[ "$(grep -c '<DataSet' "$work/run/body.pvd")" = 101 ] || { echo "quickstart_test: body.pvd is incomplete"; exit 1; }
[ "$(grep -c '<DataSet' "$work/run/fibers.pvd")" = 101 ] || { echo "quickstart_test: fibers.pvd is incomplete"; exit 1; }
if command -v pvbatch > /dev/null && command -v Xvfb > /dev/null; then
  source "$source_dir/tests/paraview/private_display.sh"
  start_private_display "$work/xvfb.log"
  pvbatch "$source_dir/scripts/render_fig9.py" "$work/run" --time 10 --size 1200 600 \
    --output "$work/fig9_10ms.png" > "$work/pvbatch.log" 2>&1 || { cat "$work/pvbatch.log"; exit 1; }
  python3 "$source_dir/tests/paraview/check_png.py" "$work/fig9_10ms.png" 1200 600
  python3 "$source_dir/tests/paraview/check_gamma_scale.py" "$work/run" "$work/pvbatch.log"
fi
echo "quickstart_test: passed"
