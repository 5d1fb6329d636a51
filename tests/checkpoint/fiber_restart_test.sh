#!/usr/bin/env bash
# Checkpoints of the fiber study: a run killed with SIGKILL after a
# checkpoint or while writing one, or stopped with SIGTERM (exit status 4, a
# checkpoint where it stopped), goes on with --restart and reproduces the
# uninterrupted run:
# summary.json to 1e-12 relative, timeseries.csv, fibers.pvd and the last
# VTU byte for byte.
#   fiber_restart_test.sh MYOCEM SOURCE_DIR WORK_DIR RANKS
set -uo pipefail
myocem=$1 source_dir=$2 work=$3 ranks=$4
rm -rf "$work" && mkdir -p "$work"
source "$(dirname "$0")/helpers.sh"
prm=$source_dir/tests/checkpoint/fibers_checkpoints.prm
compare() { # compare WHOLE DIR
  numdiff -q -r 1e-12 -a 1e-14 "$1/summary.json" "$2/summary.json" ||
    { echo "$2/summary.json differs:"; diff "$1/summary.json" "$2/summary.json"; exit 1; }
  for f in timeseries.csv fibers.pvd fibers_00020.0.vtu; do
    cmp -s "$1/$f" "$2/$f" || { echo "$2/$f differs"; exit 1; }
  done
  echo "$2: reproduces the uninterrupted run"
}
restart() { # restart DIR: --restart, which must take the checkpoint
  run_myocem "$prm" "$1" --restart; wait $pid || { cat "$1.log"; exit 1; }
  grep -q "restarted from the checkpoint" "$1.log" || { echo "$1: the restart did not use the checkpoint"; cat "$1.log"; exit 1; }
}

run_myocem "$prm" "$work/whole"; wait $pid || { cat "$work/whole.log"; exit 1; }

# SIGKILL after the first checkpoint (2 ms), at a moment that depends on the
# machine's speed (possibly while a checkpoint is being written).
# (The delay: within about one checkpoint interval, 0.1 s here.)
kill_run_after_step "$work/killed" 1 0.0$((RANDOM % 10)) run_myocem "$prm" "$work/killed"
echo "killed at checkpoint step $(sed -n 's/^step = //p' "$work/killed/checkpoint/manifest.txt")"
restart "$work/killed"
compare "$work/whole" "$work/killed"

# Killed while writing its third checkpoint (6 ms), when the new rank files
# are complete and the manifest still names the second (a test hook in
# base/checkpoint.cc): the restart takes the second, at 4 ms.
export MYOCEM_TEST_KILL_IN_CHECKPOINT=3
run_myocem "$prm" "$work/killed_writing"; wait $pid 2> /dev/null
unset MYOCEM_TEST_KILL_IN_CHECKPOINT
step=$(sed -n 's/^step = //p' "$work/killed_writing/checkpoint/manifest.txt")
[ "$step" = 2000 ] || { echo "killed while writing: the manifest names step '$step', expected 2000"; exit 1; }
ls "$work/killed_writing/checkpoint/"*step-3000* > /dev/null ||
  { echo "killed while writing: the files of step 3000 were not written"; exit 1; }
restart "$work/killed_writing"
grep -q "restarted from the checkpoint at t = 4 ms" "$work/killed_writing.log" || { cat "$work/killed_writing.log"; exit 1; }
compare "$work/whole" "$work/killed_writing"

# A run whose step was halved (Heun beyond its limit, as in the regression
# test fibers_heun_retry), killed while writing its checkpoint at 5 ms,
# after the halving: the restart goes on at the halved steps.
retry_prm=$work/heun_retry.prm
sed 's/^\( *set Maximum step halvings.*\)$/\1\n  set Checkpoint interval = 0.5/' \
  "$source_dir/tests/regression/fibers_heun_retry.prm" > "$retry_prm"
run_myocem "$retry_prm" "$work/retry_whole"; wait $pid || { cat "$work/retry_whole.log"; exit 1; }
export MYOCEM_TEST_KILL_IN_CHECKPOINT=10
run_myocem "$retry_prm" "$work/retry_killed"; wait $pid 2> /dev/null
unset MYOCEM_TEST_KILL_IN_CHECKPOINT
grep -q "^halvings = 1" "$work/retry_killed/checkpoint/manifest.txt" ||
  { echo "the checkpoint after the halving does not hold it"; cat "$work/retry_killed/checkpoint/manifest.txt"; exit 1; }
run_myocem "$retry_prm" "$work/retry_killed" --restart; wait $pid || { cat "$work/retry_killed.log"; exit 1; }
grep -q "restarted from the checkpoint at t = 4.5 ms" "$work/retry_killed.log" || { cat "$work/retry_killed.log"; exit 1; }
numdiff -q -r 1e-12 -a 1e-14 "$work/retry_whole/summary.json" "$work/retry_killed/summary.json" ||
  { echo "the restart after a halving differs"; diff "$work/retry_whole/summary.json" "$work/retry_killed/summary.json"; exit 1; }
cmp -s "$work/retry_whole/timeseries.csv" "$work/retry_killed/timeseries.csv" || { echo "retry: timeseries.csv differs"; exit 1; }
echo "$work/retry_killed: reproduces the uninterrupted run with its halving"

# SIGTERM: a checkpoint at the end of the running output interval, exit 4.
run_myocem "$prm" "$work/stopped"
stop_and_expect_exit_4 "$work/stopped"
restart "$work/stopped"
compare "$work/whole" "$work/stopped"
