# make compose-test, secured layout: laid over docker-compose.yml, deploy/compose.secured.yml and
# deploy/ci/compose.ci.yml. It points the swapped router (compose.ci.yml) at the secured router config that
# compose.secured.yml gives zenohd (TLS only on 7447, passwords, access control) and checks its health over
# TLS as the read-only user `viewer`. The router runs as root, as zenohd does in its image: the router's key
# and users.txt are readable by their owner only (deploy/setup_secrets.py).
services:
  router:
    user: "0:0"
    command:
      - "mulebot"
      - "up"
      - "--services"
      - ""
      - "--config"
      - "/etc/mulebot/zenoh/secured/router.json5"
      - "--listen"
      - "tls/[::]:7447"
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--config", "/etc/mulebot/secrets/zenoh/viewer.json5", "tls/127.0.0.1:7447"]
