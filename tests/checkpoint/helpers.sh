# Shell functions of the checkpoint tests; source after setting $myocem and
# $ranks.
run_myocem() { # run_myocem PRM DIR [extra options]: in the background, its pid in $pid
  local prm=$1 dir=$2; shift 2
  if [ "$ranks" -gt 1 ]; then
    mpirun --oversubscribe -np "$ranks" "$myocem" "$prm" -o "$dir" "$@" >> "$dir.log" 2>&1 &
  else
    "$myocem" "$prm" -o "$dir" "$@" >> "$dir.log" 2>&1 &
  fi
  pid=$!
}
wait_for_step() { # wait_for_step DIR N: until the manifest names step >= N (5 min at most)
  for _ in $(seq 3000); do
    local s
    s=$(sed -n 's/^step = //p' "$1/checkpoint/manifest.txt" 2> /dev/null)
    [ -n "$s" ] && [ "$s" -ge "$2" ] && return 0
    sleep 0.1
  done
  echo "no checkpoint of step $2 in $1"; exit 1
}
stop_ranks() { # stop_ranks DIR: SIGTERM to the ranks of the run writing DIR
  # (not to mpirun, which would turn a SIGTERM of its own into a kill)
  for p in $(pgrep -f -- "-o $1"); do
    [ "$(cat /proc/$p/comm 2> /dev/null)" = myocem ] && kill -TERM "$p"
  done
}
stop_and_expect_exit_4() { # stop_and_expect_exit_4 DIR: SIGTERM after the first checkpoint, exit 4
  wait_for_step "$1" 1
  stop_ranks "$1"
  wait $pid; local status=$?
  [ $status = 4 ] || { echo "$1: SIGTERM gave exit status $status, expected 4"; cat "$1.log"; exit 1; }
  grep -q "go on with --restart" "$1.log" || { cat "$1.log"; exit 1; }
}
kill_run_after_step() { # kill_run_after_step DIR STEP DELAY START...: runs START (which writes DIR
  # in the background and sets $pid) and SIGKILLs it DELAY seconds after its
  # checkpoint of STEP. A run that ends before the kill (a fast machine: the
  # delay is random) proves nothing; it is run again and killed at once.
  local dir=$1 step=$2 delay=$3 attempt
  shift 3
  for attempt in 1 2 3; do
    rm -rf "$dir" "$dir.log"
    "$@"
    wait_for_step "$dir" "$step"
    [ "$attempt" = 1 ] && sleep "$delay"
    pkill -9 -f -- "-o $dir"; wait $pid 2> /dev/null
    [ -f "$dir/summary.json" ] || return 0
    echo "$dir: the run ended before the kill; again, killed without the delay"
  done
  echo "$dir: the run ended before the kill three times"; exit 1
}
