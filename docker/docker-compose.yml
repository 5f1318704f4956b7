# HyReach on docker-compose: a zenoh router, the gateway, one worker of each kind and a
# simulated arm, each its own service. Start from the repository root:
#   docker/zenoh/make-credentials.sh "$HOME/.config/hyreach/zenoh"   # once: zenoh credentials
#   HYREACH_ZENOH_SECRETS="$HOME/.config/hyreach/zenoh" HYREACH_API_KEY=$(openssl rand -hex 16) \
#     docker compose -f docker/docker-compose.yml up
# Every process is a zenoh client of the router; settings come from the environment. The
# router (docker/zenoh/router.json5) admits only the identities in the credentials dictionary
# and lets each do only its part (access control: only the gateway and the control worker may
# call arm verbs); each service logs in with its own user name and password (a secret).
name: hyreach

x-hyreach: &hyreach
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: hyreach:latest
  restart: unless-stopped
  depends_on:
    zenoh:
      condition: service_healthy
  environment: &env
    PYTHONUNBUFFERED: "1"

x-worker-health: &worker-health
  interval: 10s
  timeout: 8s
  retries: 6
  start_period: 60s

services:
  zenoh:
    image: eclipse/zenoh:1.10.0
    # listens on tcp/0.0.0.0:7447, no multicast scouting, user/password logins, access control;
    # the REST API (the health check) on the container's loopback only
    command: ["-c", "/etc/hyreach/zenoh/router.json5", "--rest-http-port", "127.0.0.1:8000"]
    volumes:
      - ./zenoh/router.json5:/etc/hyreach/zenoh/router.json5:ro
    secrets:
      - zenoh_users
    ports:
      - "7447:7447"
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/@/local/router"]
      interval: 5s
      timeout: 3s
      retries: 12
      start_period: 5s

  gateway:
    <<: *hyreach
    command: ["python", "-m", "server", "--host", "0.0.0.0", "--port", "8000"]
    ports:
      - "8000:8000"
    environment:
      <<: *env
      HYREACH_API_KEY: ${HYREACH_API_KEY:?set HYREACH_API_KEY to the gateway's API key}
      HYREACH_DB_PATH: /data/hyreach.db
      HYREACH_ZENOH__MODE: client
      HYREACH_ZENOH__CONNECT: '["tcp/zenoh:7447"]'
      HYREACH_ZENOH__USER: gateway
      HYREACH_ZENOH__PASSWORD_FILE: /run/secrets/zenoh_gateway
    secrets:
      - zenoh_gateway
    volumes:
      - jobs:/data
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=3)"]
      interval: 5s
      timeout: 5s
      retries: 12
      start_period: 10s

  arm:
    <<: *hyreach
    command: ["hyreach", "worker", "arm", "--id", "arm0", "--backend", "pybullet", "--scene", "${HYREACH_SCENE:-clutter}", "--mode", "client", "--connect", "tcp/zenoh:7447"]
    environment:
      <<: *env
      HYREACH_ZENOH__USER: arm
      HYREACH_ZENOH__PASSWORD_FILE: /run/secrets/zenoh_arm
      HYREACH_SCENES_DIR: /scenes
    secrets:
      - zenoh_arm
    # scene files a reach (and HYREACH_SCENE) may name by stem: docker/scenes/ by default
    volumes:
      - ${HYREACH_SCENES_HOST_DIR:-./scenes}:/scenes:ro
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "arm", "arm0", "--mode", "client", "--connect", "tcp/zenoh:7447"]

  perception:
    <<: *hyreach
    command: ["hyreach", "worker", "perception", "--id", "perception1", "--mode", "client", "--connect", "tcp/zenoh:7447"]
    environment:
      <<: *env
      HYREACH_ZENOH__USER: perception
      HYREACH_ZENOH__PASSWORD_FILE: /run/secrets/zenoh_perception
    secrets:
      - zenoh_perception
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "perception", "perception1", "--mode", "client", "--connect", "tcp/zenoh:7447"]

  planning:
    <<: *hyreach
    command: ["hyreach", "worker", "planning", "--id", "planning1", "--mode", "client", "--connect", "tcp/zenoh:7447"]
    environment:
      <<: *env
      HYREACH_ZENOH__USER: planning
      HYREACH_ZENOH__PASSWORD_FILE: /run/secrets/zenoh_planning
    secrets:
      - zenoh_planning
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "planning", "planning1", "--mode", "client", "--connect", "tcp/zenoh:7447"]

  control:
    <<: *hyreach
    command: ["hyreach", "worker", "control", "--id", "control1", "--mode", "client", "--connect", "tcp/zenoh:7447"]
    environment:
      <<: *env
      HYREACH_ZENOH__USER: control
      HYREACH_ZENOH__PASSWORD_FILE: /run/secrets/zenoh_control
    secrets:
      - zenoh_control
    depends_on:
      zenoh:
        condition: service_healthy
      arm:
        condition: service_healthy
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "control", "control1", "--mode", "client", "--connect", "tcp/zenoh:7447"]

volumes:
  jobs:

# the zenoh credentials: made by docker/zenoh/make-credentials.sh DIR (never committed)
secrets:
  zenoh_users:
    file: ${HYREACH_ZENOH_SECRETS:?run docker/zenoh/make-credentials.sh DIR and set HYREACH_ZENOH_SECRETS=DIR}/users
  zenoh_gateway:
    file: ${HYREACH_ZENOH_SECRETS:?set HYREACH_ZENOH_SECRETS}/gateway.password
  zenoh_arm:
    file: ${HYREACH_ZENOH_SECRETS:?set HYREACH_ZENOH_SECRETS}/arm.password
  zenoh_perception:
    file: ${HYREACH_ZENOH_SECRETS:?set HYREACH_ZENOH_SECRETS}/perception.password
  zenoh_planning:
    file: ${HYREACH_ZENOH_SECRETS:?set HYREACH_ZENOH_SECRETS}/planning.password
  zenoh_control:
    file: ${HYREACH_ZENOH_SECRETS:?set HYREACH_ZENOH_SECRETS}/control.password
