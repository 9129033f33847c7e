#!/usr/bin/env bash
# The main job: installs, builds, and runs shufa-server with its embedded defaults (a SQLite
# data directory ./shufa-data, the default classifier and style, the built-in arm simulator as
# the controller) on http://127.0.0.1:8080/. Extra arguments go to the server (see --help).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)" >/dev/null
exec ./build/server/shufa-server --data "${SHUFA_DATA:-shufa-data}" "$@"
