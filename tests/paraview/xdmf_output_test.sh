#!/usr/bin/env bash
# HDF5/XDMF output (`Output/Output format = hdf5`): on 2 ranks the series
# read by ParaView's XDMF reader holds the points and values of the VTU
# series of the same run (single precision), and a run stopped with
# SIGTERM and restarted writes the series of the uninterrupted one.
#   xdmf_output_test.sh MYOCEM SOURCE_DIR WORK_DIR
set -uo pipefail
myocem=$1 source_dir=$2 work=$3 ranks=2
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 # mpirun in containers that run as root
rm -rf "$work" && mkdir -p "$work"
source "$source_dir/tests/checkpoint/helpers.sh"
hdf5() { sed 's/^\(  set Output interval = .*\)$/\1\n  set Output format = hdf5/' "$1"; }
finished() { # finished DIR: the run is done (exit 3: no twitch peak within the short run)
  wait $pid; local status=$?
  [ $status = 0 ] || [ $status = 3 ] || { echo "$1: exit status $status"; cat "$1.log"; exit 1; }
}
compare() { pvpython "$source_dir/tests/paraview/compare_series.py" "$@" || exit 1; }

view=$source_dir/tests/paraview/fig9_view.prm
hdf5 "$view" > "$work/view_hdf5.prm"
grep -q "Output format = hdf5" "$work/view_hdf5.prm" || { echo "no hdf5 entry made"; exit 1; }
run_myocem "$view" "$work/vtu"; finished "$work/vtu"
run_myocem "$work/view_hdf5.prm" "$work/hdf5"; finished "$work/hdf5"
ls "$work"/hdf5/*.vtu "$work"/hdf5/*.pvd 2> /dev/null && { echo "hdf5 output wrote VTU files"; exit 1; }
[ "$(ls "$work"/hdf5/fibers_*.h5 | wc -l)" = 4 ] || { echo "not one fibers file per output"; exit 1; }
compare "$work/vtu/fibers.pvd" "$work/hdf5/fibers.xdmf"
compare "$work/vtu/body.pvd" "$work/hdf5/body.xdmf"

# Checkpoints: the XDMF lists rebuilt after a restart are those of the
# uninterrupted run, and so are the data.
hdf5 "$source_dir/tests/checkpoint/twitch_checkpoints.prm" > "$work/twitch_hdf5.prm"
run_myocem "$work/twitch_hdf5.prm" "$work/whole"; finished "$work/whole"
run_myocem "$work/twitch_hdf5.prm" "$work/stopped"
wait_for_step "$work/stopped" 12
stop_ranks "$work/stopped"
wait $pid; status=$?
[ $status = 4 ] || { echo "SIGTERM: exit status $status, expected 4"; cat "$work/stopped.log"; exit 1; }
run_myocem "$work/twitch_hdf5.prm" "$work/stopped" --restart; finished "$work/stopped"
for f in fibers.xdmf body.xdmf; do
  cmp "$work/whole/$f" "$work/stopped/$f" || { echo "$f differs after the restart"; exit 1; }
done
compare "$work/whole/fibers.xdmf" "$work/stopped/fibers.xdmf" --tolerance 0
compare "$work/whole/body.xdmf" "$work/stopped/body.xdmf" --tolerance 0
echo "hdf5 output: the VTU values, and the uninterrupted series after a restart"
