#!/usr/bin/env bash
# The runtime stage's one RUN (docker/Dockerfile), also run inside docker/verify-runtime.sh's
# chroot: installs the packages of PACKAGES_FILE (one a line, # comments) without their
# recommends, and makes the service user.
#   shufa (uid/gid 10001, home /home/shufa), also in dialout (gid 20 in Debian): serial ports
#   /var/lib/shufa, the data directory, owned by it (a named volume starts with this owner)
# usage: runtime-setup.sh PACKAGES_FILE
set -euo pipefail
packages_file=${1:?usage: runtime-setup.sh PACKAGES_FILE}
mapfile -t packages < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' "$packages_file" | grep -v '^$')

export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${packages[@]}"
apt-get clean
rm -rf /var/lib/apt/lists/*

getent group shufa >/dev/null || groupadd --system --gid 10001 shufa
id shufa >/dev/null 2>&1 ||
  useradd --system --uid 10001 --gid shufa --groups dialout --home-dir /home/shufa \
    --create-home --shell /usr/sbin/nologin shufa
install -d -o shufa -g shufa -m 0750 /var/lib/shufa
