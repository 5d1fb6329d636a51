#!/usr/bin/env bash
# Configures and builds myocem (Release) in build/, after installing what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.log 2>&1 || { cat build.log; exit 1; }
cmake --build build -j "$(nproc)"
