# lanecastd, a replay of a simulated recording and a monitor on one network (multicast discovery,
# deploy/cyclonedds/lan.xml), with the model directory mounted so models can be hot-swapped by
# writing a new file into ./models. Data: `lanecast simulate --out data/sim` before `up`.
#   docker compose -f deploy/compose.yaml up --build
services:
  lanecastd:
    build:
      context: ..
      dockerfile: Dockerfile
    image: lanecast:latest
    command: ["--model", "/models/default.json", "--http.address=0.0.0.0", "--instance", "compose"]
    volumes:
      - ../models:/models:ro
    environment:
      CYCLONEDDS_URI: file:///etc/lanecast/cyclonedds/lan.xml
    ports:
      - "9464:9464"
  replay:
    image: lanecast:latest
    depends_on: [lanecastd]
    entrypoint: ["/usr/local/bin/lanecast"]
    command: ["replay", "/data", "--recording", "13", "--speed", "10", "--wait", "60"]
    volumes:
      - ../data/sim:/data:ro
    environment:
      CYCLONEDDS_URI: file:///etc/lanecast/cyclonedds/lan.xml
  monitor:
    image: lanecast:latest
    depends_on: [lanecastd]
    entrypoint: ["/usr/local/bin/lanecast"]
    command: ["monitor", "--recording", "/data/13", "--idle-exit", "5", "--wait", "120"]
    volumes:
      - ../data/sim:/data:ro
    environment:
      CYCLONEDDS_URI: file:///etc/lanecast/cyclonedds/lan.xml
