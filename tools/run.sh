#!/usr/bin/env bash
# The main job (for now): installs, builds, and decomposes the bundled sample character.
# Usage: tools/run.sh [IMAGE] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)" >/dev/null
image="${1:-assets/samples/yong.png}"
out="${2:-out/sample}"
./build/tools/shufa decompose "$image" --out "$out"
echo "overlay: $(realpath "$out/overlay.png")"
