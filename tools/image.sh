#!/usr/bin/env bash
# Builds docker/Dockerfile for real without a Docker engine, then runs the built image and
# checks it: Debian's debootstrap makes the base image, buildah builds (chroot isolation),
# buildah runs the server, the simulator and the checks inside it. Debian 12, as root:
#   bash tools/image.sh [WORK_DIR]     (default /var/tmp/shufa-image; docs/deploy.md)
set -euo pipefail

work=${1:-/var/tmp/shufa-image}
repo=$(cd "$(dirname "$0")/.." && pwd)
tag=localhost/shufa:latest
# vfs: overlay mounts are not allowed in every sandbox; vfs works wherever root does.
export STORAGE_DRIVER=vfs BUILDAH_ISOLATION=chroot
mkdir -p "$work"
log="$work/image.log"
: >"$log"
started=$(date +%s)
step() { echo "[$(($(date +%s) - started)) s] $*"; }
fail() {
  echo "FAIL: $*" >&2
  echo "(the steps' output is in $log)" >&2
  exit 1
}

step "tools: buildah, debootstrap"
if ! command -v buildah >/dev/null || ! command -v debootstrap >/dev/null ||
  ! command -v ss >/dev/null || ! command -v jq >/dev/null; then
  apt-get update -qq >>"$log" 2>&1
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    buildah debootstrap curl jq iproute2 ca-certificates >>"$log" 2>&1 || fail "apt-get install buildah debootstrap"
fi

# The Dockerfile's two FROM lines, made here from Debian's own packages (minbase is what the
# slim image is built from); the build stage installs everything else it needs itself.
if ! buildah images --noheading localhost/debian:bookworm-slim 2>/dev/null | grep -q .; then
  step "base image: debootstrap --variant=minbase bookworm"
  rm -rf "$work/root"
  debootstrap --variant=minbase bookworm "$work/root" >>"$log" 2>&1 || fail "debootstrap"
  rm -rf "$work/root/var/cache/apt/archives/"*.deb "$work/root/var/lib/apt/lists/"*
  container=$(buildah from scratch)
  mount=$(buildah mount "$container")
  tar -C "$work/root" -c . | tar -C "$mount" -x
  buildah umount "$container" >/dev/null
  buildah config --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    --cmd /bin/bash "$container"
  buildah commit --quiet "$container" localhost/debian:bookworm-slim >>"$log"
  buildah rm "$container" >/dev/null
  buildah tag localhost/debian:bookworm-slim localhost/debian:bookworm
  rm -rf "$work/root"
fi

# Where this machine reaches the npm registry through a proxy with its own certificate
# authority ($NODE_EXTRA_CA_CERTS), the build's npm is given it too; the image keeps neither.
volumes=()
if [[ -n ${NODE_EXTRA_CA_CERTS:-} && -f $NODE_EXTRA_CA_CERTS ]]; then
  echo "cafile=/etc/shufa-build-ca.crt" >"$work/npmrc"
  volumes=(--volume "$NODE_EXTRA_CA_CERTS:/etc/shufa-build-ca.crt:ro"
    --volume "$work/npmrc:/root/.npmrc:ro")
fi
step "buildah bud -f docker/Dockerfile (installs the build tools and compiles: minutes)"
build_started=$(date +%s)
(cd "$repo" && buildah bud --pull-never --isolation chroot --layers "${volumes[@]}" \
  -f docker/Dockerfile -t "$tag" .) >>"$log" 2>&1 || fail "buildah bud (see the end of $log)"
build_seconds=$(($(date +%s) - build_started))
size=$(buildah images --noheading --format '{{.Size}}' "$tag" | head -1)
step "built $tag in $build_seconds s, size $size"

# ---- run the image -------------------------------------------------------------------------
container=$(buildah from --pull-never "$tag")
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  buildah rm "$container" >/dev/null 2>&1 || true
}
trap cleanup EXIT
armsim_port=$((20000 + RANDOM % 20000))
server_port=$((armsim_port + 1))
token=$(head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n')
run_in() { buildah run --isolation chroot --network host "$@"; }

user=$(run_in "$container" -- id -u)
[[ $user != 0 ]] || fail "the image runs as root"
step "ok: the image's user is uid $user, not root"

# Homed, with the arm's own rates: a board configured as `shufa arm configure` leaves it.
run_in "$container" -- shufa-armsim --listen "127.0.0.1:$armsim_port" --time-scale 0 \
  --power-on home --settings arm \
  >"$work/armsim.log" 2>&1 &
pids+=($!)
run_in --env SHUFA_LISTEN="127.0.0.1:$server_port" --env SHUFA_TOKEN="$token" \
  --env SHUFA_CONTROLLER="tcp://127.0.0.1:$armsim_port" "$container" -- shufa-entrypoint \
  >"$work/server.log" 2>&1 &
pids+=($!)
base="http://127.0.0.1:$server_port"
for _ in $(seq 1 100); do
  curl -sf "$base/api/health" >/dev/null 2>&1 && break
  sleep 0.2
done
health=$(curl -sf "$base/api/health") || fail "no health answer (see $work/server.log)"
[[ $health == *'"ok":true'* ]] || fail "health: $health"
step "ok: GET /api/health: $health"
run_in --env SHUFA_LISTEN="127.0.0.1:$server_port" "$container" -- shufa-healthcheck ||
  fail "shufa-healthcheck in the image"
step "ok: shufa-healthcheck exits 0"
# The process that listens on the server's port, whoever else runs a shufa-server here.
server_pid=$(ss -Hltnp "sport = :$server_port" | grep -o 'pid=[0-9]*' | head -1 | cut -d= -f2)
server_uid=$(ps -o uid= -p "${server_pid:-0}" | tr -d ' ')
[[ -n $server_uid && $server_uid != 0 ]] || fail "shufa-server runs as uid '${server_uid}'"
step "ok: shufa-server runs as uid $server_uid"

auth=(-H "Authorization: Bearer $token")
upload=$(curl -s "${auth[@]}" --data-binary @"$repo/assets/samples/yong.png" "$base/api/characters")
character=$(jq -r .id <<<"$upload" 2>/dev/null) || fail "upload: ${upload:0:300}"
strokes=$(jq '.strokes | length' <<<"$upload")
[[ $strokes == 5 ]] || fail "永 has $strokes strokes"
step "ok: 永 uploaded as $character, 5 strokes"
job=$(curl -s "${auth[@]}" -H 'Content-Type: application/json' \
  -d "{\"character\":\"$character\"}" "$base/api/jobs")
job_id=$(jq -r .id <<<"$job" 2>/dev/null) || fail "job: ${job:0:300}"
[[ $job_id != null ]] || fail "job: ${job:0:300}"
code=$(curl -s -o /dev/null -w '%{http_code}' "${auth[@]}" -X POST "$base/api/jobs/$job_id/dispatch")
[[ $code == 202 ]] || fail "dispatch answered $code"
state=""
for _ in $(seq 1 300); do
  state=$(curl -s "$base/api/jobs/$job_id" | jq -r .state)
  [[ $state == done || $state == failed || $state == cancelled ]] && break
  sleep 0.2
done
[[ $state == done ]] || fail "the job against armsim ended '$state' (see $work/server.log)"
step "ok: job $job_id written by armsim inside the image: done"
step "PASS: the image builds, runs as uid $user, and writes through its simulator (build $build_seconds s, size $size)"
