#!/usr/bin/env bash
# Short fuzz runs of myocem's readers (also run by the test suite):
#   scripts/fuzz.sh parameters|cellml [SECONDS] [BUILD_DIR]
# parameters: the libFuzzer target fuzz/parameter_file_fuzzer (clang,
#   AddressSanitizer), built against BUILD_DIR (default build/), seeded with
#   tests/fuzz/parameter_file_seeds and every shipped prm/ study;
# cellml: tests/fuzz/cellml_fuzz.py, mutations of the seed model through the
#   whole code generator.
# A crash, hang, sanitizer report or unexpected exception fails the run and
# keeps the input.
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/.." && pwd)
what=${1:?parameters or cellml}
seconds=${2:-60}
build=${3:-$source_dir/build}
case $what in
  parameters)
    fuzz_build=$build/fuzz
    cmake -S "$source_dir/fuzz" -B "$fuzz_build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
      -DMYOCEM_SOURCE_DIR="$source_dir" -DMYOCEM_BUILD_DIR="$build" > "$fuzz_build.log" 2>&1 ||
      { cat "$fuzz_build.log"; exit 1; }
    cmake --build "$fuzz_build" >> "$fuzz_build.log" 2>&1 || { tail -50 "$fuzz_build.log"; exit 1; }
    work=$(mktemp -d)
    trap 'rm -rf "$work"' EXIT
    mkdir -p "$work/corpus" "$build/fuzz-artifacts"
    cd "$work"
    # OpenMPI's own allocations at exit are not ours to chase.
    export ASAN_OPTIONS=detect_leaks=0
    "$fuzz_build/parameter_file_fuzzer" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 \
      -close_fd_mask=1 -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/" \
      "$work/corpus" "$source_dir/tests/fuzz/parameter_file_seeds" "$source_dir/prm/cell" \
      "$source_dir/prm/fibers" "$source_dir/prm/mechanics" "$source_dir/prm/paper" 2>&1 | grep -v "^INFO\|^#[0-9]" | tail -20
    ;;
  cellml)
    python3 "$source_dir/tests/fuzz/cellml_fuzz.py" --seconds "$seconds" --keep "$build/fuzz-artifacts/cellml"
    ;;
  *) echo "fuzz.sh: parameters or cellml, not '$what'"; exit 2 ;;
esac
