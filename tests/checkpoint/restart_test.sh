#!/usr/bin/env bash
# Checkpoint and restart: a run killed with SIGKILL at a random moment (also
# while it writes) and one stopped with SIGTERM both go on with --restart
# and reproduce the uninterrupted run: summary.json to 1e-12 relative (but
# max_rank_fiber_bytes, see compare()),
# timeseries.csv and the .pvd series byte for byte.
#   restart_test.sh MYOCEM SOURCE_DIR WORK_DIR RANKS [PRM]
# PRM: the twitch to run (default tests/checkpoint/twitch_checkpoints.prm).
set -uo pipefail
myocem=$1 source_dir=$2 work=$3 ranks=$4
prm=${5:-$source_dir/tests/checkpoint/twitch_checkpoints.prm}
rm -rf "$work" && mkdir -p "$work"
source "$(dirname "$0")/helpers.sh"
run() { run_myocem "$prm" "$@"; }
compare() { # compare DIR: against the uninterrupted run
  # All keys but max_rank_fiber_bytes: it counts the work arrays of the
  # adaptive 0D steps, which keep the size of the largest set of fine
  # nodes the run has met, and a run restarted late has met fewer (seen
  # once in a dozen runs under load: 120 B of 2.65 MB).
  grep -v '"max_rank_fiber_bytes"' "$work/whole/summary.json" > "$work/whole.summary"
  grep -v '"max_rank_fiber_bytes"' "$1/summary.json" > "$1.summary"
  numdiff -q -r 1e-12 -a 1e-14 "$work/whole.summary" "$1.summary" ||
    { echo "$1/summary.json differs:"; diff "$work/whole/summary.json" "$1/summary.json"; exit 1; }
  for f in timeseries.csv body.pvd fibers.pvd fibers_00002.pvtu body_00003.0.vtu; do
    cmp -s "$work/whole/$f" "$1/$f" || { echo "$1/$f differs"; exit 1; }
  done
  echo "$1: reproduces the uninterrupted run"
}

run "$work/whole"; wait $pid || { cat "$work/whole.log"; exit 1; }

# SIGKILL, at a moment that depends on the machine's speed: after the
# checkpoint of 8 ms, within the next steps (perhaps while writing one).
kill_run_after_step "$work/killed" 8 0.$((RANDOM % 10)) run "$work/killed"
echo "killed at checkpoint step $(sed -n 's/^step = //p' "$work/killed/checkpoint/manifest.txt")"
run "$work/killed" --restart; wait $pid || { cat "$work/killed.log"; exit 1; }
compare "$work/killed"

# Stopped after its time series was complete but before its summary (the
# last file a run writes): the restart goes on from the last checkpoint.
rm "$work/killed/summary.json"
run "$work/killed" --restart; wait $pid || { cat "$work/killed.log"; exit 1; }
compare "$work/killed"

# SIGTERM: a clean stop at the end of the running step, exit status 4,
# to go on from the latest checkpoint.
run "$work/stopped"
wait_for_step "$work/stopped" 4
stop_ranks "$work/stopped"
wait $pid; status=$?
[ $status = 4 ] || { echo "SIGTERM: exit status $status, expected 4"; cat "$work/stopped.log"; exit 1; }
grep -q "go on with --restart" "$work/stopped.log" || { cat "$work/stopped.log"; exit 1; }
run "$work/stopped" --restart; wait $pid || { cat "$work/stopped.log"; exit 1; }
compare "$work/stopped"

# A restart with other parameters is refused.
sed 's/End time            = 30/End time            = 31/' "$prm" > "$work/other.prm"
if "$myocem" "$work/other.prm" -o "$work/whole" --restart 2> "$work/other.err"; then
  echo "a restart with other parameters was accepted"; exit 1
fi
grep -q "the parameters differ" "$work/other.err" || { cat "$work/other.err"; exit 1; }
echo "restart with other parameters refused"

# A restart of a run that has finished is refused, says so, and leaves its
# output as it was.
cp "$work/whole/timeseries.csv" "$work/whole.timeseries"
run "$work/whole" --restart
if wait $pid; then echo "a restart of a finished run was accepted"; exit 1; fi
grep -q "has finished" "$work/whole.log" || { cat "$work/whole.log"; exit 1; }
cmp -s "$work/whole/timeseries.csv" "$work/whole.timeseries" || { echo "the refused restart changed the output"; exit 1; }
echo "restart of a finished run refused"
