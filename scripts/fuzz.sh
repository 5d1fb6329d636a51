#!/usr/bin/env bash
# Short fuzz runs of myocem's readers (also run by the test suite):
#   scripts/fuzz.sh parameters|cellml [SECONDS] [BUILD_DIR]
# parameters: the libFuzzer target fuzz/parameter_file_fuzzer (clang,
#   AddressSanitizer), built against BUILD_DIR (default build/), seeded with
#   tests/fuzz/parameter_file_seeds, every shipped prm/ study and inputs
#   with lines of 10^5-10^6 characters and deep nesting (-max_len 1 MiB);
# cellml: the libFuzzer target fuzz/cellml_fuzzer (the Python code generator
#   in an embedded interpreter, its line coverage fed to libFuzzer), seeded
#   with tests/fuzz/cellml_seeds, the shipped Hodgkin & Huxley model
#   (cellml_fuzz_target.py --write-seeds) and the dictionary
#   tests/fuzz/cellml.dict.
# A crash, hang, sanitizer report or unexpected exception fails the run and
# keeps the input.
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/.." && pwd)
what=${1:?parameters or cellml}
seconds=${2:-60}
build=${3:-$source_dir/build}
build_fuzzers() {
  fuzz_build=$build/fuzz
  # The system's Python to embed (not one that a version manager put first
  # on PATH), where there is one.
  local python=()
  [ -x /usr/bin/python3 ] && python=(-DPython3_EXECUTABLE=/usr/bin/python3)
  cmake -S "$source_dir/fuzz" -B "$fuzz_build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DMYOCEM_SOURCE_DIR="$source_dir" -DMYOCEM_BUILD_DIR="$build" "${python[@]}" > "$fuzz_build.log" 2>&1 ||
    { cat "$fuzz_build.log"; exit 1; }
  cmake --build "$fuzz_build" --target "$1" >> "$fuzz_build.log" 2>&1 || { tail -50 "$fuzz_build.log"; exit 1; }
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
  mkdir -p "$work/corpus" "$build/fuzz-artifacts"
  cd "$work"
}
# libFuzzer's options of both targets; its progress lines are left out.
run_fuzzer() { # run_fuzzer TARGET [libFuzzer options and corpus directories]
  local target=$1; shift
  "$fuzz_build/$target" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 -close_fd_mask=1 \
    -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/$target-" "$work/corpus" "$@" 2>&1 |
    grep -v "^INFO\|^#[0-9]" | tail -20
  return "${PIPESTATUS[0]}"
}
case $what in
  parameters)
    build_fuzzers parameter_file_fuzzer
    # OpenMPI's own allocations at exit are not ours to chase.
    export ASAN_OPTIONS=detect_leaks=0
    # Seeds with long lines and deep nesting, written here (too large to
    # keep): libFuzzer mutates them within -max_len, so that the lengths at
    # which a recursive parser or a regular expression would overflow the
    # stack are reached in every run. Values longer than 65536 characters
    # are refused by length; those below reach deal.II and its messages.
    mkdir -p "$work/long_seeds"
    long=$(head -c 300000 /dev/zero | tr '\0' x)
    printf 'set %s = 1\n' "$long" > "$work/long_seeds/long_name.prm"
    printf 'set Study type = single cell\nsubsection Time stepping\n  set End time = %s\nend\n' "$long" \
      > "$work/long_seeds/long_value.prm"
    printf 'set Study type = single cell\nsubsection Time stepping\n  set End time = %s\nend\n' \
      "${long:0:60000}" > "$work/long_seeds/long_value_below_limit.prm"
    printf 'set Study type = muscle\nsubsection Muscle\n  set Stretches = %s1.2\nend\n' \
      "$(head -c 12000 /dev/zero | sed 's/\x0/1.1, /g')" > "$work/long_seeds/long_list.prm"
    { for _ in $(seq 20000); do echo "subsection Cell model"; done; } > "$work/long_seeds/deep_nesting.prm"
    run_fuzzer parameter_file_fuzzer -max_len=1048576 "$work/long_seeds" "$source_dir/tests/fuzz/parameter_file_seeds" \
      "$source_dir/prm/cell" "$source_dir/prm/fibers" "$source_dir/prm/mechanics" "$source_dir/prm/paper"
    ;;
  cellml)
    build_fuzzers cellml_fuzzer
    # The interpreter's own allocations at exit are not ours to chase.
    export ASAN_OPTIONS=detect_leaks=0
    python3 "$source_dir/tests/fuzz/cellml_fuzz_target.py" --write-seeds "$work/seeds"
    run_fuzzer cellml_fuzzer -dict="$source_dir/tests/fuzz/cellml.dict" "$work/seeds" \
      "$source_dir/tests/fuzz/cellml_seeds"
    ;;
  *) echo "fuzz.sh: parameters or cellml, not '$what'"; exit 2 ;;
esac
