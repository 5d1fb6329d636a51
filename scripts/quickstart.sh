#!/usr/bin/env bash
# Installs, builds the program (not the tests and benchmarks) and runs the
# default study prm/quickstart.prm: a single twitch of the coupled muscle on
# 2 MPI ranks, about a minute. The output goes to output/quickstart/
# (replacing an earlier quickstart run); with ParaView's pvbatch present,
# Fig. 9-like renderings are added. Lists the files at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh myocem-bin
out=output/quickstart
# OpenMPI refuses root unless told; two ranks on two cores.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OPENBLAS_NUM_THREADS=1
ranks=$(( $(nproc) >= 2 ? 2 : 1 ))
mpirun -np "$ranks" --oversubscribe ./build/bin/myocem prm/quickstart.prm -o "$out" --overwrite
renderings=()
if command -v pvbatch > /dev/null; then
  # Debian's ParaView renders through X: a private display where there is none.
  run_pvbatch() {
    if [ -n "${DISPLAY:-}" ]; then pvbatch "$@"; else xvfb-run -a -s "-screen 0 1920x1200x24" pvbatch "$@"; fi
  }
  for t in 10 40; do # action potentials on their way; near the peak of the twitch
    if run_pvbatch scripts/render_fig9.py "$out" --time "$t" --output "$out/fig9_${t}ms.png" > "$out/render.log" 2>&1; then
      renderings+=("$out/fig9_${t}ms.png")
    else
      echo "quickstart: the rendering at $t ms failed (see $out/render.log)"
    fi
  done
else
  echo "quickstart: pvbatch not found, no renderings (Debian: paraview python3-paraview xvfb)"
fi
cat <<TEXT

The quickstart's output, in $out/:
  summary.json                    key figures: rise time, peak stress, sarcomere lengths, conduction velocity
  timeseries.csv                  nominal stress (N/cm^2), sarcomere lengths (um), ... over time (ms)
  nominal_stress.png              its plot (gnuplot script: nominal_stress.gp)
  body.pvd, body_*.pvtu           the deformed body (u, p, J, fiber stretch, gamma, Cauchy stress), every 2 ms
  fibers.pvd, fibers_*.pvtu       the fibers on the deformed body (Vm, gamma, sarcomere length), every 2 ms
  used_parameters.prm             every parameter of the run
TEXT
for r in "${renderings[@]}"; do echo "  ${r#$out/}                   Fig. 9-like view (scripts/render_fig9.py)"; done
cat <<TEXT

Open the series in ParaView:
  paraview $out/body.pvd $out/fibers.pvd
(Apply; on body.pvd: Filters > Warp By Vector (u) to see the deformation; colour the fibers by Vm_mV; Play.)
TEXT
