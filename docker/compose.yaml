# shufa with a simulated arm: `docker compose -f docker/compose.yaml up --build` from the
# repository root (README, "Deploy"). The web UI and API: http://127.0.0.1:8080/.
# Settings from the environment or a .env file beside this file:
#   SHUFA_TOKEN       the access token (64 lowercase hex: openssl rand -hex 32); unset, the
#                     server makes one at first start and keeps it in the data volume
#                     (docker compose exec server cat /var/lib/shufa/token). compose.secret.yaml reads it from a file instead.
#   SHUFA_BIND        the host address the port is published on (default 127.0.0.1: this
#                     machine only; the API speaks plain HTTP, put TLS in front before widening)
#   SHUFA_PORT        the host port (default 8080)
#   SHUFA_CONTROLLER  the arm controller (default tcp://armsim:2323, the simulator below; a real
#                     one: tcp://HOST:PORT, or serial with compose.serial.yaml). Set it empty to
#                     use the controller chosen on the Settings page (kept in the data volume).
#   SHUFA_PUBLIC_HOSTS the names clients reach it by besides 127.0.0.1 and localhost (comma
#                     separated, e.g. studio.example,192.168.1.5 with SHUFA_BIND widened)
x-image: &image
  image: shufa:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile

services:
  server:
    <<: *image
    environment:
      SHUFA_CONTROLLER: ${SHUFA_CONTROLLER-tcp://armsim:2323}
      SHUFA_TOKEN: ${SHUFA_TOKEN:-}
      SHUFA_PUBLIC_HOSTS: ${SHUFA_PUBLIC_HOSTS:-}
    ports:
      - "${SHUFA_BIND:-127.0.0.1}:${SHUFA_PORT:-8080}:8080"
    volumes:
      - shufa-data:/var/lib/shufa
    depends_on:
      armsim:
        condition: service_healthy
    restart: unless-stopped
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    # SIGTERM stops it cleanly (a running job is failed, as after any restart).
    stop_grace_period: 20s

  # The GRBL controller simulator (docs/armsim.md), reachable only on this compose network:
  # GRBL has no authentication, so its port is not published. Powered up at the home pose
  # with the arm file's rates, so that the first Write works; without these two flags it
  # powers up as a real board does (docs/machine.md).
  armsim:
    <<: *image
    command: ["shufa-armsim", "--listen", "0.0.0.0:2323", "--power-on", "home", "--settings", "arm"]
    # Healthy while it listens on 2323 (0x0913): read from /proc, not by connecting, since
    # the simulator serves one client at a time and would turn the server away meanwhile.
    healthcheck:
      test: ["CMD", "grep", "-q", ":0913 00000000:0000 0A", "/proc/net/tcp"]
      interval: 30s
      timeout: 5s
      start_period: 5s
      retries: 3
    restart: unless-stopped
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]

volumes:
  shufa-data:
    name: shufa-data  # the same volume whatever the project is called
