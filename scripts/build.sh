#!/usr/bin/env bash
# Configures and builds myocem (Release) in build/, after installing what is missing.
#   scripts/build.sh            everything: the program, the tests, the benchmarks
#   scripts/build.sh myocem-bin the program alone (build/bin/myocem and its library)
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.log 2>&1 || { cat build.log; exit 1; }
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build build -j "$(nproc)" "${targets[@]}"
