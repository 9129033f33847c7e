#!/usr/bin/env bash
# Checks docker/Dockerfile's runtime stage without a Docker engine: a Debian 12 chroot gets
# the stage's packages from the same script (docker/runtime-setup.sh with
# docker/runtime-packages.txt), the files that the stage copies from the build stage
# (docker/stage-runtime.sh, from this tree's build), and the stage's ENV; then shufa-armsim and
# shufa-server run in it as the non-root user, and the server is used over real HTTP:
# health (and the image's HEALTHCHECK), the web UI, an upload decomposed and classified, a
# preview frame rendered through EGL (Mesa's llvmpipe), the controller test against the
# armsim found by name as in compose, a job written to it, a clean stop; then a restart with
# the token from a secret file, the data still there.
# The binaries' compiled-in paths point into this source tree, which the chroot does not
# have: every file the image needs must come through the ENV, as in the image.
#
# usage (root, Debian 12, after the build): bash docker/verify-runtime.sh [ROOT]
#   ROOT         the chroot, outside any git tree (default /var/tmp/shufa-runtime-root); it is
#                rebuilt from ROOT.base.tar (a minbase bookworm made by mmdebstrap the first
#                time, about 3 minutes) on every run, so that it holds exactly those packages
#   BUILD_DIR    the build tree with the binaries and data/ (default: build)
# It prints one "ok ..." line per check and exits non-zero at the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
src=$PWD
root=${1:-/var/tmp/shufa-runtime-root}
build=${BUILD_DIR:-build}
build=$(cd "$build" && pwd)
base_tar=$root.base.tar

fail() {
  echo "FAIL: $*" >&2
  exit 1
}
ok() { echo "ok   $*"; }

[[ $(id -u) == 0 ]] || fail "run as root (chroot, mount)"
for binary in server/shufa-server tools/armsim/shufa-armsim tools/shufa; do
  [[ -x $build/$binary ]] || fail "$build/$binary is missing: build first"
done
{ command -v curl && command -v jq; } >/dev/null || fail "needs curl and jq (tools/install-deps.sh)"
if git -C "$(dirname "$root")" rev-parse >/dev/null 2>&1; then
  fail "$root is inside a git tree: choose a ROOT outside it"
fi

# --- a fresh Debian 12 root -------------------------------------------------------------------
if [[ ! -s $base_tar ]]; then
  command -v mmdebstrap >/dev/null ||
    { apt-get update -q && apt-get install -y -q --no-install-recommends mmdebstrap; }
  # minbase: the essential packages and apt, what debian:bookworm-slim holds too.
  mmdebstrap --variant=minbase --mode=root bookworm "$base_tar.tmp" \
    "deb http://deb.debian.org/debian bookworm main" \
    "deb http://deb.debian.org/debian bookworm-updates main" \
    "deb http://deb.debian.org/debian-security bookworm-security main"
  mv "$base_tar.tmp" "$base_tar"
fi

pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for mount in dev/shm dev proc sys; do
    mountpoint -q "$root/$mount" 2>/dev/null && umount -l "$root/$mount"
  done
  return 0
}
trap cleanup EXIT

for mount in dev/shm dev proc sys; do
  if mountpoint -q "$root/$mount" 2>/dev/null; then umount -l "$root/$mount"; fi
done
rm -rf "$root"
mkdir -p "$root"
tar -C "$root" -xf "$base_tar"
# What a container gets: /proc, a read-only /sys, a small /dev of its own.
mount -t proc proc "$root/proc"
mount -t sysfs -o ro sysfs "$root/sys"
mount -t tmpfs -o mode=755,nosuid dev "$root/dev"
mknod -m 666 "$root/dev/null" c 1 3
mknod -m 666 "$root/dev/zero" c 1 5
mknod -m 666 "$root/dev/full" c 1 7
mknod -m 666 "$root/dev/random" c 1 8
mknod -m 666 "$root/dev/urandom" c 1 9
mknod -m 666 "$root/dev/tty" c 5 0
ln -s /proc/self/fd "$root/dev/fd"
ln -s /proc/self/fd/0 "$root/dev/stdin"
ln -s /proc/self/fd/1 "$root/dev/stdout"
ln -s /proc/self/fd/2 "$root/dev/stderr"
mkdir -p "$root/dev/shm" "$root/dev/pts"
mount -t tmpfs -o mode=1777,nosuid,nodev shm "$root/dev/shm"
cp /etc/resolv.conf "$root/etc/resolv.conf"
ok "fresh bookworm root at $root"

# --- the runtime stage: packages and user, the copied files, the ENV -------------------------
mkdir -p "$root/tmp/shufa-setup"
cp docker/runtime-packages.txt docker/runtime-setup.sh "$root/tmp/shufa-setup/"
chroot "$root" bash /tmp/shufa-setup/runtime-setup.sh /tmp/shufa-setup/runtime-packages.txt \
  >"$root.setup.log" 2>&1 || fail "runtime-setup.sh in the chroot (see $root.setup.log)"
rm -rf "$root/tmp/shufa-setup"
ok "runtime packages installed: $(sed -e 's/#.*//' docker/runtime-packages.txt | xargs)"
ok "root size with the runtime packages (shufa's files not yet in): $(du -sh --exclude=proc --exclude=sys --exclude=dev "$root" | cut -f1)"

bash docker/stage-runtime.sh "$src" "$build" "$root"
ok "files staged as the Dockerfile copies them: $(du -sh "$root/opt/shufa" | cut -f1) in /opt/shufa"

missing=$(chroot "$root" sh -c 'ldd /usr/local/bin/shufa-server /usr/local/bin/shufa-armsim /usr/local/bin/shufa' | grep 'not found' || true)
[[ -z $missing ]] || fail "libraries missing in the runtime root: $missing"
ok "ldd: every library of shufa-server, shufa-armsim, shufa resolves"

# The runtime stage's ENV, USER and WORKDIR, read from the Dockerfile itself.
mapfile -t image_env < <(awk '
  /^FROM .* AS runtime/ { runtime = 1 }
  runtime && /^ENV / { env = 1; sub(/^ENV /, "") }
  env { line = $0; more = sub(/\\$/, "", line); n = split(line, words, " ");
        for (i = 1; i <= n; i++) if (words[i] ~ /=/) print words[i];
        if (!more) env = 0 }' docker/Dockerfile)
image_user=$(awk '/^FROM .* AS runtime/ { r = 1 } r && /^USER / { print $2 }' docker/Dockerfile)
workdir=$(awk '/^FROM .* AS runtime/ { r = 1 } r && /^WORKDIR / { print $2 }' docker/Dockerfile)
[[ ${#image_env[@]} -gt 0 && -n $image_user && -n $workdir ]] || fail "cannot read ENV/USER/WORKDIR"
uid=$(chroot "$root" id -u "$image_user")
gid=$(chroot "$root" id -g "$image_user")
groups=$(chroot "$root" id -G "$image_user" | tr ' ' ',')
[[ $uid != 0 ]] || fail "the image's user is root"
data=$(printf '%s\n' "${image_env[@]}" | sed -n 's/^SHUFA_DATA=//p')
ok "user $image_user (uid $uid, groups $groups), workdir $workdir, data $data, ${#image_env[@]} ENV"

# Sets cmd to run COMMAND in the chroot as the image would: its user, its ENV, its WORKDIR,
# through the entrypoint ("${cmd[@]}" &: $! is the process itself).
image_command() {
  cmd=(chroot --userspec="$uid:$gid" --groups="$groups" "$root" /usr/bin/env -i -C "$workdir"
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME="/home/$image_user"
    "${image_env[@]}" "${extra_env[@]}" /usr/local/bin/shufa-entrypoint "$@")
}
logs=$root.logs
rm -rf "$logs"
mkdir -p "$logs"
touch "$logs/start"  # what the services write after this is listed at the end

# --- armsim, reached by its compose service name ---------------------------------------------
extra_env=()
image_command shufa-armsim --listen 127.0.0.1:0 --time-scale 0 --power-on home --settings arm
"${cmd[@]}" >"$logs/armsim.out" 2>"$logs/armsim.err" &
armsim_pid=$!
pids+=("$armsim_pid")
for _ in $(seq 100); do
  grep -q 'listening on' "$logs/armsim.out" && break
  sleep 0.1
done
arm_port=$(sed -n 's/.*listening on tcp:\/\/127.0.0.1:\([0-9]*\).*/\1/p' "$logs/armsim.out")
[[ -n $arm_port ]] || fail "shufa-armsim did not start: $(cat "$logs/armsim.err")"
echo "127.0.0.1 armsim" >>"$root/etc/hosts"  # compose's DNS gives the service's name
armsim_uid=$(ps -o uid= -p "$armsim_pid" | tr -d ' ')
[[ $armsim_uid == "$uid" ]] || fail "shufa-armsim runs as uid $armsim_uid, not $uid"
ok "shufa-armsim listens on port $arm_port as uid $armsim_uid"

# --- the server, with its token from the environment (compose's SHUFA_TOKEN) ----------------
new_token() { od -An -N32 -tx1 /dev/urandom | tr -d ' \n'; }
token=$(new_token)
extra_env=(SHUFA_LISTEN=127.0.0.1:0 "SHUFA_CONTROLLER=tcp://armsim:$arm_port" "SHUFA_TOKEN=$token")
# Starts the image's CMD (no arguments) with extra_env; sets server_pid and port.
start_server() {
  local name=$1
  image_command
  "${cmd[@]}" >"$logs/$name.out" 2>"$logs/$name.err" &
  server_pid=$!
  pids+=("$server_pid")
  for _ in $(seq 300); do
    grep -q 'listening on' "$logs/$name.out" && break
    kill -0 "$server_pid" 2>/dev/null || break
    sleep 0.1
  done
  port=$(sed -n 's/.*listening on http:\/\/127.0.0.1:\([0-9]*\)\/.*/\1/p' "$logs/$name.out")
  [[ -n $port ]] || fail "shufa-server did not start: $(cat "$logs/$name.out" "$logs/$name.err")"
  server_uid=$(ps -o uid= -p "$server_pid" | tr -d ' ')
  [[ $server_uid == "$uid" ]] || fail "shufa-server runs as uid $server_uid, not $uid"
}
# Ends the server with SIGTERM, as docker stop does; fails unless it exits 0.
stop_server() {
  kill -TERM "$server_pid"
  wait "$server_pid" && server_exit=0 || server_exit=$?
  [[ $server_exit == 0 ]] || fail "shufa-server exited $server_exit after SIGTERM"
}
start_server server
ok "shufa-server listens on port $port as uid $server_uid"
url=http://127.0.0.1:$port
auth=(-H "Authorization: Bearer $token")

stored=$(tr -d '\n' <"$root$data/token")
[[ $stored == "$token" ]] || fail "the token file does not hold \$SHUFA_TOKEN"
[[ $(stat -c '%a %u' "$root$data/token") == "600 $uid" ]] || fail "token file: $(stat -c '%a %u' "$root$data/token")"
! grep -q "$token" "$logs/server.out" "$logs/server.err" || fail "the token is in the server's output"
ok "the access token came from \$SHUFA_TOKEN (token file 0600, not printed)"

health=$(curl -sf "$url/api/health")
[[ $(jq -r .ok <<<"$health") == true ]] || fail "GET /api/health: $health"
ok "GET /api/health: $health"
extra_env=("SHUFA_LISTEN=127.0.0.1:$port")
image_command shufa-healthcheck
"${cmd[@]}" || fail "the image's HEALTHCHECK (shufa-healthcheck) fails"
ok "HEALTHCHECK shufa-healthcheck exits 0"

curl -sf "$url/" | grep -q '<html' || fail "GET / does not serve the web UI"
ok "GET / serves web/index.html from \$SHUFA_WEB_DIR"
arms=$(curl -sf "$url/api/arms" | jq -c '[.arms[] | select(.builtin) | .name]')
[[ $arms == '["paper-4dof"]' ]] || fail "built-in arms: $arms"
styles=$(curl -sf "$url/api/styles" | jq -c '[.styles[].name] | sort')
[[ $styles == '["kai-bold","kai-mean"]' ]] || fail "styles: $styles"
ok "built-in arm $arms and styles $styles"

status=$(curl -s -o /dev/null -w '%{http_code}' -F image=@assets/samples/yong.png "$url/api/characters")
[[ $status == 401 ]] || fail "an upload without the token: $status"
character=$(curl -sf "${auth[@]}" -F image=@assets/samples/yong.png "$url/api/characters")
C=$(jq -r .id <<<"$character")
strokes=$(jq '.strokes | length' <<<"$character")
typed=$(jq '[.strokes[] | select(.type != null and .confidence != null)] | length' <<<"$character")
[[ $strokes == 5 && $typed == 5 ]] || fail "永 decomposed into $strokes strokes, $typed classified"
curl -sf -o "$logs/overlay.png" "$url/api/characters/$C/files/overlay.png"
ok "upload without the token 401; 永 decomposed: $strokes strokes, types $(jq -c '[.strokes[].type]' <<<"$character")"

render=$(curl -sf "$url/api/render")
[[ $(jq -r .available <<<"$render") == true ]] || fail "GET /api/render: $render"
ok "GET /api/render: $(jq -r .renderer <<<"$render")"
job=$(curl -sf "${auth[@]}" -d "{\"character\": \"$C\"}" "$url/api/jobs")
J=$(jq -r .id <<<"$job")
[[ $(jq -r .preflight.ok <<<"$job") == true ]] || fail "job preflight: $(jq -c .preflight <<<"$job")"
curl -sf -o "$logs/frame.png" "$url/api/jobs/$J/frame?t=2&az=200&el=30"
[[ $(head -c 8 "$logs/frame.png" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] ||
  fail "the frame is not a PNG"
size=$(od -An -j16 -N8 -tu1 "$logs/frame.png" | awk '{print $3 * 256 + $4 "x" $7 * 256 + $8}')
[[ $size == 640x480 ]] || fail "the frame is $size"
ok "job $J planned ($(jq .lines <<<"$job") lines, $(jq .duration_s <<<"$job") s); frame at t=2 s: PNG $size, $(stat -c %s "$logs/frame.png") bytes (EGL)"

controller=$(curl -sf "$url/api/controller" | jq -r .url)
[[ $controller == "tcp://armsim:$arm_port" ]] || fail "controller $controller"
tested=$(curl -sf "${auth[@]}" -d '' "$url/api/controller/test")
[[ $(jq -r .ok <<<"$tested") == true ]] || fail "controller test: $tested"
ok "controller test of $controller: $(jq -c '{ok, build, state, rx_buffer}' <<<"$tested")"
curl -sf "${auth[@]}" -d '' "$url/api/jobs/$J/dispatch" >/dev/null || fail "dispatch"
for _ in $(seq 600); do
  state=$(curl -sf "$url/api/jobs/$J" | jq -r .state)
  [[ $state == running ]] || break
  sleep 0.1
done
[[ $state == "done" ]] || fail "the job ended $state: $(curl -s "$url/api/jobs/$J" | jq -c '{error}')"
ok "job written to the armsim over TCP: $state"

outsiders=$(find "$root$data" ! -uid "$uid" | head -3)
[[ -z $outsiders ]] || fail "files in the data directory not owned by $image_user: $outsiders"
# Where the services wrote outside the data volume: what a read-only root would have to allow.
written=$(find "$root" -xdev -newer "$logs/start" -type f ! -path "$root$data/*" \
  ! -path "$root/etc/hosts" -printf '/%P\n' | cut -d/ -f1-4 | sort -u | xargs)
ok "data directory owned by $image_user; files written outside it: ${written:-none}"

stop_server
ok "SIGTERM: shufa-server exits 0"
extra_env=("SHUFA_LISTEN=127.0.0.1:$port")
image_command shufa-healthcheck
! "${cmd[@]}" 2>/dev/null || fail "shufa-healthcheck passes with the server stopped"
ok "shufa-healthcheck fails with the server stopped"

# --- a restart: a bad token is refused; the token from a secret file; the data is kept -------
extra_env=(SHUFA_LISTEN=127.0.0.1:0 SHUFA_TOKEN=not-hex)
image_command
"${cmd[@]}" >/dev/null 2>"$logs/bad-token.err" && refused=0 || refused=$?
[[ $refused == 2 && $(wc -l <"$logs/bad-token.err") == 1 ]] ||
  fail "a bad \$SHUFA_TOKEN: exit $refused, $(cat "$logs/bad-token.err")"
ok "a bad \$SHUFA_TOKEN: exit 2, $(cat "$logs/bad-token.err")"
secret_token=$(new_token)
mkdir -p "$root/run/secrets"
printf '%s\n' "$secret_token" >"$root/run/secrets/shufa_token"
chmod 0444 "$root/run/secrets/shufa_token"  # as compose mounts a file secret: read-only
extra_env=(SHUFA_LISTEN=127.0.0.1:0 "SHUFA_CONTROLLER=tcp://armsim:$arm_port"
  SHUFA_TOKEN_FILE=/run/secrets/shufa_token)
start_server restart
url=http://127.0.0.1:$port
kept=$(curl -sf "$url/api/characters" | jq -r '.characters[].id')
[[ $kept == "$C" ]] || fail "after the restart the characters are: $kept"
[[ $(curl -sf "$url/api/jobs/$J" | jq -r .state) == "done" ]] || fail "the job's state was lost"
status=$(curl -s -o /dev/null -w '%{http_code}' "${auth[@]}" -d '' "$url/api/controller/test")
[[ $status == 401 ]] || fail "the replaced token still works: $status"
tested=$(curl -sf -H "Authorization: Bearer $secret_token" -d '' "$url/api/controller/test")
[[ $(jq -r .ok <<<"$tested") == true ]] || fail "controller test with the secret's token: $tested"
ok "restarted with \$SHUFA_TOKEN_FILE: character and job kept, the old token 401, the new one works"
stop_server

kill -TERM "$armsim_pid"
wait "$armsim_pid" && armsim_exit=0 || armsim_exit=$?
[[ $armsim_exit == 0 ]] || fail "shufa-armsim exited $armsim_exit after SIGTERM"
pids=()
ok "SIGTERM: shufa-server and shufa-armsim exit 0"
echo "verified: the runtime stage of docker/Dockerfile (logs and the frame in $logs)"
