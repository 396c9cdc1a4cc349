# lanecastd, a replay of a simulated recording and a monitor scoring its intents, on one network
# (multicast discovery, deploy/cyclonedds/lan.xml), with the model directory mounted so models can
# be hot-swapped by writing a new file into ./models. The recordings: `lanecast simulate --out
# data/sim` on the host first (any user may read them; the containers run as uid 10001).
#   docker compose -f deploy/compose.yaml up --build --exit-code-from monitor
# `--exit-code-from monitor` ends the run when the monitor has scored the replay, with its exit
# code. LANECAST_IMAGE names an image built already (with `up --no-build`).
services:
  lanecastd:
    build:
      context: ..
      dockerfile: Dockerfile
    image: ${LANECAST_IMAGE:-lanecast:latest}
    command: ["--model", "/models/default.json", "--http.address=0.0.0.0", "--instance", "compose"]
    volumes:
      - ../models:/models:ro
    environment:
      CYCLONEDDS_URI: file:///etc/lanecast/cyclonedds/lan.xml
    ports:
      - "9464:9464"
  replay:
    image: ${LANECAST_IMAGE:-lanecast:latest}
    depends_on: [lanecastd]
    # The replay, then idle: Compose ends an `up --exit-code-from monitor` when any container
    # exits, and the monitor scores the last intents for a few seconds after the replay's end.
    entrypoint: ["/bin/sh", "-c"]
    command: ["/usr/local/bin/lanecast replay /data --recording 13 --speed 10 --wait 60 && exec sleep 600"]
    stop_grace_period: 1s
    healthcheck:
      disable: true  # the image's check is lanecastd's /healthz
    volumes:
      - ../data/sim:/data:ro
    environment:
      CYCLONEDDS_URI: file:///etc/lanecast/cyclonedds/lan.xml
  monitor:
    image: ${LANECAST_IMAGE:-lanecast:latest}
    depends_on: [lanecastd]
    entrypoint: ["/usr/local/bin/lanecast"]
    command: ["monitor", "--recording", "/data/13", "--idle-exit", "5", "--wait", "120", "--quiet"]
    healthcheck:
      disable: true
    volumes:
      - ../data/sim:/data:ro
    environment:
      CYCLONEDDS_URI: file:///etc/lanecast/cyclonedds/lan.xml
