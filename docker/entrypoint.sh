#!/usr/bin/env bash
# The image's entry point (shufa-entrypoint). With no command, or options only, it runs
# shufa-server; any other command (shufa-armsim, shufa) runs as given.
# The access token can come from outside: $SHUFA_TOKEN_FILE (a compose or swarm secret,
# /run/secrets/...) or $SHUFA_TOKEN, 64 lowercase hex characters (`openssl rand -hex 32`).
# It is written to $SHUFA_DATA/token, which the server reads; without either, the server
# makes a token the first time, prints it once and keeps it in the data volume.
set -euo pipefail

if (($# == 0)) || [[ $1 == -* ]]; then
  set -- shufa-server "$@"
fi

if [[ $1 == shufa-server ]]; then
  token=""
  if [[ -n ${SHUFA_TOKEN_FILE:-} ]]; then
    if [[ ! -r $SHUFA_TOKEN_FILE ]]; then
      echo "shufa-entrypoint: cannot read \$SHUFA_TOKEN_FILE $SHUFA_TOKEN_FILE (is the secret readable by uid $(id -u)?)" >&2
      exit 2
    fi
    token=$(tr -d '[:space:]' <"$SHUFA_TOKEN_FILE")
  elif [[ -n ${SHUFA_TOKEN:-} ]]; then
    token=$SHUFA_TOKEN
  fi
  unset SHUFA_TOKEN
  if [[ -n $token ]]; then
    if [[ ! $token =~ ^[0-9a-f]{64}$ ]]; then
      echo "shufa-entrypoint: the access token must be 64 lowercase hex characters (openssl rand -hex 32)" >&2
      exit 2
    fi
    data=${SHUFA_DATA:-shufa-data}
    mkdir -p "$data"
    # Replaced whole, never half-written: the server refuses a damaged token file.
    (umask 077 && printf '%s\n' "$token" >"$data/token.new")
    mv -f "$data/token.new" "$data/token"
  fi
fi

exec "$@"
