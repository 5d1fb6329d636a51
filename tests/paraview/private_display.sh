# Sourced by the tests that render with pvbatch: start_private_display LOG
# starts an Xvfb display of their own and exports DISPLAY. Debian's ParaView
# renders through X; the display is waited for until its socket exists
# (xvfb-run races on a loaded machine) and kept from resetting when a client
# leaves (-noreset: connections made during a reset fail with "bad X server
# connection"). The server is stopped when the shell exits.
start_private_display() {
  local log=$1 display=$(( 100 + $$ % 800 ))
  Xvfb ":$display" -screen 0 1920x1200x24 -nolisten tcp -noreset > "$log" 2>&1 &
  private_display_pid=$!
  trap 'kill $private_display_pid 2> /dev/null || true' EXIT
  for _ in $(seq 100); do
    [ -S "/tmp/.X11-unix/X$display" ] && break
    sleep 0.1
  done
  export DISPLAY=":$display"
}
