#!/usr/bin/env bash
# Installs everything shufa needs on Debian 12 (run as root): the C++ toolchain
# and libraries from Debian, the Kai fonts, chromium (the web UI test), curl and jq (the API
# examples in docs/api.md), iproute2 (ss reads the listen backlog in a test), and the npm
# packages pinned by package-lock.json (ground truth, and playwright-core for the UI test);
# clang with its sanitizer and libFuzzer runtimes and llvm-symbolizer (tools/fuzz.sh, the
# sanitizer suite of tools/test.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config git clang-format
  libopencv-dev libeigen3-dev libsvm-dev libcpp-httplib-dev nlohmann-json3-dev
  libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  libsqlite3-dev libgtest-dev libgmock-dev libfreetype-dev
  libpng-dev libjpeg-dev libtiff-dev libwebp-dev
  fonts-arphic-gkai00mp fonts-arphic-ukai
  chromium
  curl jq iproute2
  clang libclang-rt-14-dev llvm
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  missing+=(nodejs npm)
fi
if ((${#missing[@]})); then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [[ ! -d node_modules/hanzi-writer-data ]] || [[ ! -d node_modules/playwright-core ]] || [[ package-lock.json -nt node_modules/.package-lock.json ]]; then
  npm ci --no-audit --no-fund --loglevel=error
fi
