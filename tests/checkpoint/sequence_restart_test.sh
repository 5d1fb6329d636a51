#!/usr/bin/env bash
# Checkpoints of study sequences: a force-length sequence (the results of
# each stretch done) and the force-velocity study (the activated state and
# each velocity window done). Killed with SIGKILL after a checkpoint, or
# stopped with SIGTERM (exit status 4), each goes on with --restart and
# reproduces the uninterrupted run: summary.json to 1e-12 relative, the
# relation's CSV byte for byte.
#   sequence_restart_test.sh MYOCEM SOURCE_DIR WORK_DIR RANKS
set -uo pipefail
myocem=$1 source_dir=$2 work=$3 ranks=$4
rm -rf "$work" && mkdir -p "$work"
source "$(dirname "$0")/helpers.sh"
run() { run_myocem "$@"; }
compare() { # compare WHOLE DIR CSV
  numdiff -q -r 1e-12 -a 1e-14 "$1/summary.json" "$2/summary.json" ||
    { echo "$2/summary.json differs:"; diff "$1/summary.json" "$2/summary.json"; exit 1; }
  cmp -s "$1/$3" "$2/$3" || { echo "$2/$3 differs"; exit 1; }
  echo "$2: reproduces the uninterrupted run"
}
check_restarted() { # the restart took the work done from the checkpoint
  grep -q "restarted" "$1.log" || { echo "$1: the restart did not use the checkpoint"; cat "$1.log"; exit 1; }
}

for study in force_length force_velocity; do
  prm=$source_dir/tests/checkpoint/${study}_checkpoints.prm
  run "$prm" "$work/$study-whole"; wait $pid || { cat "$work/$study-whole.log"; exit 1; }

  # SIGKILL after the first checkpoint (a stretch, or the activated state),
  # at a moment that depends on the machine's speed.
  kill_run_after_step "$work/$study-killed" 1 0.$((RANDOM % 10)) run "$prm" "$work/$study-killed"
  echo "$study: killed at checkpoint step $(sed -n 's/^step = //p' "$work/$study-killed/checkpoint/manifest.txt")"
  run "$prm" "$work/$study-killed" --restart; wait $pid || { cat "$work/$study-killed.log"; exit 1; }
  check_restarted "$work/$study-killed"
  compare "$work/$study-whole" "$work/$study-killed" "$study.csv"

  # SIGTERM: a clean stop, exit status 4.
  run "$prm" "$work/$study-stopped"
  stop_and_expect_exit_4 "$work/$study-stopped"
  run "$prm" "$work/$study-stopped" --restart; wait $pid || { cat "$work/$study-stopped.log"; exit 1; }
  check_restarted "$work/$study-stopped"
  compare "$work/$study-whole" "$work/$study-stopped" "$study.csv"
done
