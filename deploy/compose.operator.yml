# The operator host: a second router meshed with the robot host's, and the recorder. See docs/deploy.md.
#
#   ROBOT_HOST=robot.lan docker compose -f deploy/compose.operator.yml up -d
#
# The robot host publishes its router on the network with MULEBOT_BIND=0.0.0.0 (docker-compose.yml).
# This router connects to it (and retries forever while the link is down); the recorder is a client of
# this router, so recording goes on on this host while the robot's own services never wait for it.
# Paths are relative to this file's directory (deploy/).
name: mulebot-operator

services:
  router:
    image: eclipse/zenoh:1.10.2
    restart: unless-stopped
    command:
      - "--config"
      - "/etc/mulebot/zenoh/operator-router.json5"
      - "--connect"
      - "tcp/${ROBOT_HOST:?set ROBOT_HOST to the robot host's name or address}:7447"
      - "--rest-http-port"
      - "8000"
    volumes:
      - ./zenoh:/etc/mulebot/zenoh:ro
    ports:
      - "${MULEBOT_BIND:-127.0.0.1}:7447:7447/tcp"
      - "${MULEBOT_BIND:-127.0.0.1}:8000:8000/tcp"
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/@/local/router"]
      interval: 5s
      timeout: 3s
      retries: 12

  recorder:
    image: mulebot:0.1.0
    build: ..
    init: true
    restart: unless-stopped
    stop_grace_period: 10s
    depends_on:
      router:
        condition: service_healthy
    command: ["python", "-m", "mulebot.services.recorder", "--robot", "${MULEBOT_ROBOT:-mule1}", "--split-duration-s", "600"]
    cpu_shares: 110
    volumes:
      - recordings:/data/recordings
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/recorder"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

volumes:
  recordings:
