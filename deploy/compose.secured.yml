# The secured robot host, laid over docker-compose.yml (run from the repository root):
#
#   .venv/bin/python deploy/setup_secrets.py      # once: deploy/secrets/ (git-ignored), see docs/deploy.md
#   docker compose -f docker-compose.yml -f deploy/compose.secured.yml up -d
#
# The router listens on TLS only (deploy/zenoh/secured/router.json5: user/password authentication and
# access control); each service logs in as its own user with deploy/secrets/zenoh/<service>.json5. The
# REST plugin listens on the router container's loopback only, for its health check: HTTP carries no
# credentials and the plugin's session sits inside the router, so it must not be reachable from outside.
# The live tools (profile live) log in as the operator user `client`; their own WebSocket and HTTP ports ask
# for no credentials, so whoever reaches those ports drives the robot as `client` (docs/deploy.md).
# Paths are relative to the first compose file's directory (the repository root).
x-secrets: &secrets ./deploy/secrets:/etc/mulebot/secrets:ro

services:
  router:
    command: ["--config", "/etc/mulebot/zenoh/secured/router.json5", "--rest-http-port", "127.0.0.1:8000"]
    volumes: [*secrets]
  sim:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/sim.json5 }
    volumes: [*secrets]
  fk:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/fk.json5 }
    volumes: [*secrets]
  ik:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/ik.json5 }
    volumes: [*secrets]
  gait:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/gait.json5 }
    volumes: [*secrets]
  arms:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/arms.json5 }
    volumes: [*secrets]
  viz:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/viz.json5 }
    volumes: [*secrets]
  mission:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/mission.json5 }
    volumes: [*secrets]
  recorder:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/recorder.json5 }
    volumes: [*secrets]
  live:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/client.json5 }
    volumes: [*secrets]
  console:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/client.json5 }
    volumes: [*secrets]
  replay:
    environment: { ZENOH_CONFIG: /etc/mulebot/secrets/zenoh/replay.json5 }
    volumes: [*secrets]
