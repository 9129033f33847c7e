#!/usr/bin/env bash
# Runs every ```sh example of docs/api.md, in order, against a real shufa-server on a free
# port with a fresh data directory: an example that fails (curl --fail-with-body on any 4xx
# or 5xx, jq on a missing field, any non-zero exit) fails the test. The first example, which
# starts the server, is replaced by this script's own start. Training examples use a small
# corpus set (SHUFA_CORPUS_DATASET: the build's first 400 strokes) so that they take seconds.
set -euo pipefail
server=${1:?usage: api_examples.sh SHUFA_SERVER BUILD_DIR}
build_dir=${2:?usage: api_examples.sh SHUFA_SERVER BUILD_DIR}
cd "$(dirname "$0")/../.."

work=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
jq '.strokes |= .[:400]' "$build_dir/data/stroke-dataset.json" > "$work/corpus.json"

SHUFA_CORPUS_DATASET="$work/corpus.json" "$server" --listen 127.0.0.1:0 --data "$work/data" \
  --armsim-time-scale 0 > "$work/server.out" 2> "$work/server.err" &
pid=$!
for _ in $(seq 1 300); do
  port=$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\).*|\1|p' "$work/server.out" | head -1)
  [[ -n "$port" ]] && break
  sleep 0.1
done
[[ -n "${port:-}" ]] || { echo "the server did not start: $(cat "$work/server.err")" >&2; exit 1; }

# The examples, their address pointed at this server, curl made to fail on HTTP errors.
awk '/^```sh/{f=1; n++; next} /^```/{f=0} f && n > 1' docs/api.md |
  sed "s|http://127.0.0.1:8080|http://127.0.0.1:$port|g" > "$work/examples.sh"
count=$(grep -c '^```sh' docs/api.md)
{
  echo 'set -euo pipefail'
  echo 'curl() { command curl --fail-with-body "$@"; }'
  echo "T=\$(cat '$work/data/token')"
  cat "$work/examples.sh"
} > "$work/run.sh"
if ! bash "$work/run.sh" > "$work/run.out" 2>&1; then
  echo "an example of docs/api.md failed; its output:" >&2
  tail -c 2000 "$work/run.out" | cut -c1-300 >&2
  echo "--- server log:" >&2
  tail -20 "$work/server.err" >&2
  exit 1
fi
echo "all $((count - 1)) examples of docs/api.md ran (besides starting the server)"
