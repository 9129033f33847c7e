# The access token from a file, as a compose secret, instead of $SHUFA_TOKEN:
#   (umask 022; openssl rand -hex 32 > docker/shufa-token)   # readable by the container's uid
#   docker compose -f docker/compose.yaml -f docker/compose.secret.yaml up -d
# The file is bind-mounted at /run/secrets/shufa_token; shufa-entrypoint writes it to the
# data volume's token file at every start (a changed secret replaces the old token).
services:
  server:
    environment:
      SHUFA_TOKEN_FILE: /run/secrets/shufa_token
    secrets:
      - shufa_token

secrets:
  shufa_token:
    file: ${SHUFA_TOKEN_SECRET:-./shufa-token}
