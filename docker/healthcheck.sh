#!/usr/bin/env bash
# The image's HEALTHCHECK (shufa-healthcheck): GET /api/health on the server's own port
# ($SHUFA_LISTEN), healthy when it answers {"ok":true,...}. Bash's /dev/tcp: no curl in the image.
set -euo pipefail
port=${SHUFA_LISTEN:-127.0.0.1:8080}
port=${port##*:}
exec 3<>"/dev/tcp/127.0.0.1/$port"
printf 'GET /api/health HTTP/1.0\r\nHost: localhost\r\nConnection: close\r\n\r\n' >&3
response=$(timeout 5 cat <&3)
[[ $response == "HTTP/1.1 200"* && $response == *'"ok":true'* ]]
