#!/usr/bin/env bash
# Output of a chosen subset of the fibers (Muscle/Fiber output stride and
# Muscle/Fiber output list) on 2 ranks: fibers.pvd holds exactly the fibers
# asked for, whichever rank owns them, in both output formats; a list that
# names a fiber the muscle does not have is refused.
#   fiber_subset_test.sh MYOCEM SOURCE_DIR WORK_DIR
set -uo pipefail
myocem=$1 source_dir=$2 work=$3
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 # mpirun in containers that run as root
rm -rf "$work" && mkdir -p "$work"
view=$source_dir/tests/paraview/fig9_view.prm # 4 compartments of 2 x 2 fibers, numbered 0 to 15
variant() { # variant NAME ENTRY...: the view with these entries in subsection Muscle
  local name=$1; shift
  { cat "$view"; echo "subsection Muscle"; for e in "$@"; do echo "  set $e"; done; echo "end"; } > "$work/$name.prm"
}
run() { # run NAME: exit 0 or 3 (no twitch peak within the short run)
  mpirun --oversubscribe -np 2 "$myocem" "$work/$1.prm" -o "$work/$1" > "$work/$1.log" 2>&1
  local status=$?
  [ $status = 0 ] || [ $status = 3 ] || { echo "$1: exit status $status"; cat "$work/$1.log"; exit 1; }
}
fibers_in() { # fibers_in DIR: the fiber numbers in its last fibers output, sorted
  pvpython - "$1" <<'PY'
import sys
import numpy as np
from paraview import servermanager
from paraview.simple import MergeBlocks, OpenDataFile
from paraview.vtk.numpy_interface import dataset_adapter as dsa
import os
d = sys.argv[1]
reader = OpenDataFile(os.path.join(d, "fibers.xdmf" if os.path.exists(os.path.join(d, "fibers.xdmf")) else "fibers.pvd"))
merged = MergeBlocks(Input=reader)
merged.UpdatePipeline(reader.TimestepValues[-1])
data = dsa.WrapDataObject(servermanager.Fetch(merged))
print(" ".join(str(int(f)) for f in sorted(set(np.asarray(data.PointData["fiber"]).tolist()))))
PY
}
expect() { # expect DIR "NUMBERS"
  local got
  got=$(fibers_in "$work/$1") || exit 1
  [ "$got" = "$2" ] || { echo "$1: fibers '$got' in the output, expected '$2'"; exit 1; }
  echo "$1: fibers $got"
}
variant all;    run all;    expect all "$(seq -s " " 0 15)"
variant stride "Fiber output stride = 4"; run stride; expect stride "0 4 8 12"
variant list "Fiber output list = 3, 1"; run list; expect list "1 3"
{ cat "$work/list.prm"; printf 'subsection Output\n  set Output format = hdf5\nend\n'; } > "$work/list_hdf5.prm"
run list_hdf5; expect list_hdf5 "1 3"
variant bad "Fiber output list = 1, 16"
if mpirun --oversubscribe -np 2 "$myocem" "$work/bad.prm" -o "$work/bad" > "$work/bad.log" 2>&1; then
  echo "a list naming fiber 16 of 16 was accepted"; exit 1
fi
grep -q "bad.prm:.*'Muscle/Fiber output list': fiber 16 does not exist (the muscle has 16 fibers" "$work/bad.log" ||
  { cat "$work/bad.log"; exit 1; }
[ ! -e "$work/bad" ] || { echo "the refused run left $work/bad"; exit 1; }
echo "fiber subsets: as asked for, in both formats; a bad list refused"
