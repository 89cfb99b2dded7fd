# The robot host: a zenohd router and one process per mulebot service. See docs/deploy.md.
#
#   docker compose up -d                        # router, sim, fk, ik, gait, arms, viz
#   docker compose --profile record up -d       # ... and the MCAP recorder (volume `recordings`)
#   docker compose --profile live up -d         # ... and the live tools: Foxglove bridge :8765, console :8080
#   docker compose --profile replay run --rm replay python -m mulebot.services.replay recordings/<file>.mcap
#   docker compose -f docker-compose.yml -f deploy/compose.secured.yml up -d   # TLS, passwords, ACL
#
# Every service is a Zenoh client of `router` (deploy/zenoh/service.json5, via ZENOH_CONFIG in the image):
# multicast scouting does not cross Docker's bridge network. MULEBOT_ROBOT (default mule1) is the robot
# id of every key; MULEBOT_BIND (default 127.0.0.1) is the host address the router's ports are published
# on: set it to 0.0.0.0 for an operator host to reach this one (docs/deploy.md, two hosts).
name: mulebot

x-mulebot: &mulebot
  image: mulebot:0.1.0
  build: .
  init: true
  restart: unless-stopped
  stop_grace_period: 10s
  depends_on:
    router:
      condition: service_healthy

services:
  router:
    image: eclipse/zenoh:1.10.2
    restart: unless-stopped
    command: ["--config", "/etc/mulebot/zenoh/router.json5", "--rest-http-port", "8000"]
    volumes:
      - ./deploy/zenoh:/etc/mulebot/zenoh:ro
    ports:
      - "${MULEBOT_BIND:-127.0.0.1}:7447:7447/tcp"
      - "${MULEBOT_BIND:-127.0.0.1}:8000:8000/tcp"
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/@/local/router"]
      interval: 5s
      timeout: 3s
      retries: 12

  sim:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.sim", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 1024
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/sim"]
      interval: 10s
      timeout: 8s
      start_period: 60s
      retries: 3

  fk:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.fk", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 110
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/fk"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  ik:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.ik", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 1024
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/ik"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  gait:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.gait", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 1024
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/gait"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  arms:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.arms", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 335
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/arms"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  viz:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.viz", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 110
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/viz"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  mission:
    <<: *mulebot
    command: ["python", "-m", "mulebot.services.mission", "--robot", "${MULEBOT_ROBOT:-mule1}"]
    cpu_shares: 110
    healthcheck:
      test: ["CMD", "mulebot-healthcheck", "--alive", "mulebot/${MULEBOT_ROBOT:-mule1}/alive/mission"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  recorder:
    <<: *mulebot
    profiles: ["record"]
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

  # The live tools (profile live; docs/live.md): the Foxglove bridge and the browser console, clients of the
  # router like any operator tool. They listen on every address of their container, for the published port;
  # they declare no liveliness token, so their health check is a request to their own server.
  live:
    <<: *mulebot
    profiles: ["live"]
    command: ["mulebot", "live", "--robot", "${MULEBOT_ROBOT:-mule1}", "--host", "0.0.0.0", "--port", "8765"]
    cpu_shares: 110
    ports:
      - "${MULEBOT_BIND:-127.0.0.1}:8765:8765/tcp"
    healthcheck:
      test: ["CMD", "python", "-m", "mulebot.services.supervisor.probe", "foxglove", "ws://127.0.0.1:8765", "--robot", "${MULEBOT_ROBOT:-mule1}"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  console:
    <<: *mulebot
    profiles: ["live"]
    command: ["mulebot", "console", "--robot", "${MULEBOT_ROBOT:-mule1}", "--host", "0.0.0.0", "--port", "8080"]
    cpu_shares: 110
    ports:
      - "${MULEBOT_BIND:-127.0.0.1}:8080:8080/tcp"
    healthcheck:
      test: ["CMD", "python", "-m", "mulebot.services.supervisor.probe", "http", "http://127.0.0.1:8080/"]
      interval: 10s
      timeout: 8s
      start_period: 30s
      retries: 3

  replay:
    <<: *mulebot
    profiles: ["replay"]
    restart: "no"
    command: ["python", "-m", "mulebot.services.replay", "--robot", "${MULEBOT_ROBOT:-mule1}", "recordings/replay.mcap"]
    cpu_shares: 1024
    volumes:
      - recordings:/data/recordings:ro

volumes:
  recordings:
