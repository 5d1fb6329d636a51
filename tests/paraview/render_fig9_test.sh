#!/usr/bin/env bash
# Runs a short coupled study with output, renders the Fig. 9-like view of
# its output at 4 ms (action potentials halfway along the fibers) and at
# its end headless with pvbatch under a private Xvfb display, and checks
# that the PNGs have content: the Vm colours, and the body shaded by gamma.
#   render_fig9_test.sh MYOCEM SOURCE_DIR WORK_DIR
set -euo pipefail
myocem=$1 source_dir=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
"$myocem" "$source_dir/tests/paraview/fig9_view.prm" -o "$work/run" > "$work/run.log" 2>&1 || {
  status=$?
  # 3: the twitch has no peak within 12 ms (null in the summary); the output is complete.
  [ $status = 3 ] || { cat "$work/run.log"; exit 1; }
}
source "$source_dir/tests/paraview/private_display.sh"
start_private_display "$work/xvfb.log"
pvbatch "$source_dir/scripts/render_fig9.py" "$work/run" --size 1200 600 \
  --time 4 --output "$work/fig9.png" > "$work/pvbatch.log" 2>&1 || { cat "$work/pvbatch.log"; exit 1; }
grep "wrote" "$work/pvbatch.log"
python3 "$source_dir/tests/paraview/check_png.py" "$work/fig9.png" 1200 600
# At the end of the run (12 ms, the action potentials have left the
# fibers): gamma coloured on the range of the whole series.
pvbatch "$source_dir/scripts/render_fig9.py" "$work/run" --size 1200 600 \
  --output "$work/fig9_end.png" > "$work/pvbatch_end.log" 2>&1 || { cat "$work/pvbatch_end.log"; exit 1; }
python3 "$source_dir/tests/paraview/check_png.py" "$work/fig9_end.png" 1200 600 --no-vm
python3 "$source_dir/tests/paraview/check_gamma_scale.py" "$work/run" "$work/pvbatch_end.log"
