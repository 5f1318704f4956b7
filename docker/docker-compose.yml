# HyReach on docker-compose: a zenoh router, the gateway, one worker of each kind and a
# simulated arm, each its own service. Start from the repository root:
#   HYREACH_API_KEY=$(openssl rand -hex 16) docker compose -f docker/docker-compose.yml up
# Every process is a zenoh client of the router; settings come from the environment.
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
    command: ["--listen", "tcp/0.0.0.0:7447", "--rest-http-port", "8000", "--no-multicast-scouting"]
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
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "arm", "arm0", "--mode", "client", "--connect", "tcp/zenoh:7447"]

  perception:
    <<: *hyreach
    command: ["hyreach", "worker", "perception", "--id", "perception1", "--mode", "client", "--connect", "tcp/zenoh:7447"]
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "perception", "perception1", "--mode", "client", "--connect", "tcp/zenoh:7447"]

  planning:
    <<: *hyreach
    command: ["hyreach", "worker", "planning", "--id", "planning1", "--mode", "client", "--connect", "tcp/zenoh:7447"]
    healthcheck:
      <<: *worker-health
      test: ["CMD", "hyreach", "live", "planning", "planning1", "--mode", "client", "--connect", "tcp/zenoh:7447"]

  control:
    <<: *hyreach
    command: ["hyreach", "worker", "control", "--id", "control1", "--mode", "client", "--connect", "tcp/zenoh:7447"]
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
