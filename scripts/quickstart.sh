#!/usr/bin/env bash
# Installs, builds and runs the default study prm/quickstart.prm; the output
# goes to output/quickstart/ (replacing an earlier quickstart run).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
./build/bin/myocem prm/quickstart.prm --overwrite
