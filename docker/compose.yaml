# The twin spread over seven containers, each its own host on one network: the six lockstep
# nodes and a recorder, plus an optional Foxglove bridge (profile "viz").
#
#   docker compose -f docker/compose.yaml up --build         (from the repository root)
#   docker compose -f docker/compose.yaml stop recorder      (SIGINT: finishes bags/wt1.mcap)
#   docker compose -f docker/compose.yaml --profile viz up   (also Foxglove on 127.0.0.1:8765)
#   docker compose -f docker/compose.yaml run --rm tools windtwin monitor --namespace /wt1
#
# Discovery: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET lets the containers find each other by
# multicast on the compose network "twin" (a private bridge); ROS_DOMAIN_ID keeps this twin
# apart from other ROS graphs on that network. Outside compose the image keeps LOCALHOST.
# Each node waits at the start barrier until the whole graph (and, with
# extra_subscribers:=1, the recorder) has matched, so start order does not matter.
name: windtwin

x-twin-node: &twin-node
  image: windtwin:jazzy
  build:                 # one image for every service (built once, then cached)
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-42}
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    RMW_IMPLEMENTATION: rmw_fastrtps_cpp
  networks: [twin]
  init: true
  stop_signal: SIGINT
  stop_grace_period: 10s
  restart: "no"

services:
  wind:
    <<: *twin-node
    hostname: wind
    command: [ros2, run, windtwin_ros, windtwin_wind, --ros-args,
              -r, "__node:=wind", -r, "__ns:=/wt1",
              -p, "clock_topic:=/clock", -p, "extra_subscribers:=1"]

  aero:
    <<: *twin-node
    hostname: aero
    command: [ros2, run, windtwin_ros, windtwin_aero, --ros-args,
              -r, "__node:=aero", -r, "__ns:=/wt1", -p, "extra_subscribers:=1"]

  rotor:
    <<: *twin-node
    hostname: rotor
    command: [ros2, run, windtwin_ros, windtwin_rotor, --ros-args,
              -r, "__node:=rotor", -r, "__ns:=/wt1", -p, "extra_subscribers:=1"]

  drivetrain:
    <<: *twin-node
    hostname: drivetrain
    command: [ros2, run, windtwin_ros, windtwin_drivetrain, --ros-args,
              -r, "__node:=drivetrain", -r, "__ns:=/wt1", -p, "extra_subscribers:=1"]

  tower:
    <<: *twin-node
    hostname: tower
    command: [ros2, run, windtwin_ros, windtwin_tower, --ros-args,
              -r, "__node:=tower", -r, "__ns:=/wt1", -p, "extra_subscribers:=1"]

  controller:
    <<: *twin-node
    hostname: controller
    command: [ros2, run, windtwin_ros, windtwin_controller, --ros-args,
              -r, "__node:=controller", -r, "__ns:=/wt1", -p, "extra_subscribers:=1"]

  recorder:
    <<: *twin-node
    hostname: recorder
    volumes:
      - ../bags:/bags
    command: [windtwin, record, --output, /bags/wt1.mcap, --overwrite,
              /wt1/wind/inflow, /wt1/aero/loads, /wt1/rotor/state, /wt1/drivetrain/state,
              /wt1/tower/state, /wt1/control/command, /wt1/diagnostics, /clock]

  foxglove:
    <<: *twin-node
    hostname: foxglove
    profiles: [viz]
    # Inside its container the bridge must listen on all interfaces to be reachable through
    # the published port; the port is published on the host's loopback only.
    ports:
      - "127.0.0.1:8765:8765"
    command: [windtwin, monitor, --foxglove, --namespace, /wt1, --host, 0.0.0.0, --port, "8765"]

  tools:
    <<: *twin-node
    hostname: tools
    profiles: [tools]
    stdin_open: true
    tty: true
    command: [windtwin, topics, --namespace, /wt1]

networks:
  twin:
    driver: bridge
