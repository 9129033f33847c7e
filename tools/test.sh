#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test (CTest); then the same tests under
# AddressSanitizer + UndefinedBehaviorSanitizer (tools/sanitize.sh) and each fuzzer for 30 s
# (tools/fuzz.sh) in a clang build of their own (build-sanitize). Run as root on Debian 12.
# SHUFA_QUICK=1 stops after the plain suite (a quick local run; CI runs everything).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHUFA_WERROR=ON
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)"
if [[ "${SHUFA_QUICK:-0}" == 1 ]]; then
  echo "SHUFA_QUICK=1: sanitizer suite and fuzzers skipped"
  exit 0
fi
SHUFA_SANITIZE_BUILD_DIR=build-sanitize bash tools/sanitize.sh
SHUFA_FUZZ_BUILD_DIR=build-sanitize bash tools/fuzz.sh "${SHUFA_FUZZ_SECONDS:-30}"
