#!/usr/bin/env bash
# Installs, builds and runs the whole test suite with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Tests run two at a time on two cores: one BLAS thread each.
export OPENBLAS_NUM_THREADS=1
ctest --test-dir build -j "$(nproc)" --output-on-failure --timeout 600
