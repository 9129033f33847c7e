#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer (clang, the build that
# also holds the fuzzers: SHUFA_FUZZ implies SHUFA_SANITIZE). Reuses the classifier the main
# build trained (build/data) instead of training again. What is left out and why:
# docs/reliability.md, "Sanitizers".
#   tools/sanitize.sh [CTEST ARGS, e.g. -R Gesture]    env: SHUFA_SANITIZE_BUILD_DIR (build-sanitize)
set -euo pipefail
cd "$(dirname "$0")/.."
build="${SHUFA_SANITIZE_BUILD_DIR:-build-sanitize}"
jobs="$(nproc)"

# -O1 with line tables only: sanitizer reports keep file:line, and the build (most of this
# stage's time in CI) is much cheaper than -O2 -g. Same flags in sanitize.sh and fuzz.sh:
# they share the build.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Sanitize "-DCMAKE_CXX_FLAGS_SANITIZE=-O1 -gline-tables-only" \
  -DCMAKE_CXX_COMPILER=clang++ -DSHUFA_FUZZ=ON -DSHUFA_WERROR=ON >/dev/null
if [[ -f build/data/stroke-classifier.bin && ! -f "$build/data/stroke-classifier.bin" ]]; then
  mkdir -p "$build/data"
  cp build/data/* "$build/data/"
  touch "$build/data/"*
fi
cmake --build "$build" -j"$jobs" --target shufa_tests

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/tools/sanitizer/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# Every test, the accuracy floors of tests/eval included: a clang build must hold them too.
ctest --test-dir "$build" --output-on-failure -j"$jobs" "$@"
