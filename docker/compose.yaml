# trirotor-sil in containers: a zenoh router, three vehicles (a simulator and an autopilot each, sysids
# 1..3), the bridge with its UDP port published on the host, and MAVProxy on request.
#
#     docker compose -f docker/compose.yaml up --build                     # router, vehicles, bridge
#     docker compose -f docker/compose.yaml --profile mavproxy up --build  # ... and MAVProxy
#
# A ground station on the host talks to the bridge's published port, as to a vehicle that listens:
# QGroundControl: a UDP link with server 127.0.0.1:14550; MAVProxy: --master udpout:127.0.0.1:14550;
# MAVSDK: connect("udpout://127.0.0.1:14550"); pymavlink / tri-gcs: --connect udpout:127.0.0.1:14550.
# Every vehicle keeps its sysid through the bridge. Vehicles on other hosts join the same bus with
# tri-autopilot --zenoh tcp/THIS_HOST:7447 (the router's port is published too).
# Vehicles 1 and 2 run their sim link on TCP between two containers; vehicle 3 runs it over the bus.
# More vehicles: copy a pair with the next sysid (sysids must differ; seeds may).
#
# No container engine runs on this project's machines: tests/test_docker_files.py checks this file
# statically (YAML, every command a real entry point parsed by its own argparse, ports consistent).

name: trirotor-sil

x-tri: &tri
  image: trirotor-sil:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  init: true             # signals reach the Python process, which closes its zenoh session and exits
  stop_grace_period: 10s
  restart: "no"

services:
  router:
    <<: *tri
    command: ["tri-gcs", "router", "--listen", "tcp/0.0.0.0:7447"]
    ports:
      - "7447:7447/tcp"

  sim1:
    <<: *tri
    command: ["tri-sim", "--host", "0.0.0.0", "--port", "4560", "--seed", "1", "--speed", "1"]
  ap1:
    <<: *tri
    command: ["tri-autopilot", "--sim", "tcp:sim1:4560", "--sysid", "1", "--seed", "1",
              "--zenoh", "tcp/router:7447", "--mavlink", "none"]
    depends_on: [sim1, router]

  sim2:
    <<: *tri
    command: ["tri-sim", "--host", "0.0.0.0", "--port", "4560", "--seed", "2", "--speed", "1"]
  ap2:
    <<: *tri
    command: ["tri-autopilot", "--sim", "tcp:sim2:4560", "--sysid", "2", "--seed", "2",
              "--zenoh", "tcp/router:7447", "--mavlink", "none"]
    depends_on: [sim2, router]

  sim3:
    <<: *tri
    command: ["tri-sim", "--link", "zenoh:tcp/router:7447", "--sysid", "3", "--seed", "3", "--speed", "1"]
    depends_on: [router]
  ap3:
    <<: *tri
    command: ["tri-autopilot", "--sim", "zenoh:tcp/router:7447", "--sysid", "3", "--seed", "3",
              "--zenoh", "tcp/router:7447", "--mavlink", "none"]
    depends_on: [sim3, router]

  bridge:
    <<: *tri
    command: ["tri-gcs", "bridge", "--zenoh", "tcp/router:7447", "--udp", "udpin:0.0.0.0:14550"]
    ports:
      - "14550:14550/udp"
    depends_on: [router]

  mavproxy:
    <<: *tri
    profiles: ["mavproxy"]
    command: ["mavproxy.py", "--master", "udpout:bridge:14550", "--daemon", "--no-state",
              "--out", "udpin:0.0.0.0:14551"]
    ports:
      - "14551:14551/udp"
    depends_on: [bridge]
