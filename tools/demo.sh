#!/usr/bin/env bash
# A demo from the command line: installs, builds, decomposes the bundled sample
# character, then plans its writing and streams it to the built-in arm simulator over TCP.
# Usage: tools/demo.sh [IMAGE] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)" >/dev/null
image="${1:-assets/samples/yong.png}"
out="${2:-out/sample}"
./build/tools/shufa decompose "$image" --out "$out"
echo "overlay: $(realpath "$out/overlay.png")"

# The arm simulator on a free loopback port, ten times faster than real time.
mkdir -p "$out"
./build/tools/armsim/shufa-armsim --listen 127.0.0.1:0 --time-scale 0.1 \
  --log "$out/armsim-joints.csv" >"$out/armsim.out" 2>&1 &
armsim=$!
trap 'kill "$armsim" 2>/dev/null || true' EXIT
for _ in $(seq 50); do grep -q 'listening on' "$out/armsim.out" && break; sleep 0.1; done
url=$(grep -o 'tcp://[0-9.]*:[0-9]*' "$out/armsim.out")
# It powers up as a real controller: position 0, the firmware's slow rates (docs/machine.md).
./build/tools/shufa arm status "$url"
./build/tools/shufa arm set-pose "$url" --home
./build/tools/shufa arm configure "$url"
./build/tools/shufa write "$image" --gcode "$out/writing.gcode"
./build/tools/shufa write "$image" --dispatch "$url"
echo "joint log of the simulated arm: $(realpath "$out/armsim-joints.csv")"
