# make compose-test (deploy/ci/compose_test.sh): the one override laid over docker-compose.yml, where the
# eclipse/zenoh image cannot be pulled. It swaps the router, and only the router, for a router built from this
# project: the mulebot image running `mulebot up --services ''` (the Zenoh router that `mulebot up` runs, with
# no services), listening on 7447 as router.json5 says. That router has no REST plugin, so port 8000 is not
# published and the health check is a Zenoh client session to the router (deploy/healthcheck.py, in the image
# as mulebot-healthcheck). Every other service, volume, port and health check is docker-compose.yml's own.
# Paths are relative to the first compose file's directory (the repository root).
services:
  router:
    image: mulebot:0.1.0
    command:
      - "mulebot"
      - "up"
      - "--services"
      - ""
      - "--config"
      - "/etc/mulebot/zenoh/router.json5"
      - "--listen"
      - "tcp/[::]:7447"
    ports: !override
      - "${MULEBOT_BIND:-127.0.0.1}:7447:7447/tcp"
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "tcp/127.0.0.1:7447"]
      interval: 5s
      timeout: 5s
      retries: 12
