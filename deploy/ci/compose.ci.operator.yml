# make compose-test, the operator layout: laid over deploy/compose.operator.yml, as deploy/ci/compose.ci.yml
# is over docker-compose.yml. It swaps the operator router, and only the router, for the router that `mulebot
# up --services ''` runs (the eclipse/zenoh image cannot be pulled where the run happens), with the committed
# command line's config and `--connect` to the robot host; no REST plugin, so port 8000 is not published and
# the health check is a Zenoh client session to the router (deploy/healthcheck.py, in the image as
# mulebot-healthcheck). The recorder is compose.operator.yml's own. Paths are relative to the first compose
# file's directory (deploy/).
services:
  router:
    image: mulebot:0.1.0
    command:
      - "mulebot"
      - "up"
      - "--services"
      - ""
      - "--config"
      - "/etc/mulebot/zenoh/operator-router.json5"
      - "--connect"
      - "tcp/${ROBOT_HOST:?set ROBOT_HOST to the robot host's name or address}:7447"
      - "--listen"
      - "tcp/[::]:7447"
    ports: !override
      - "${MULEBOT_BIND:-127.0.0.1}:7447:7447/tcp"
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "tcp/127.0.0.1:7447"]
      interval: 5s
      timeout: 5s
      retries: 12
