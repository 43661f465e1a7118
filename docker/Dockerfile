# windtwin on the official ROS 2 Jazzy image (Docker Hub library/ros, tag jazzy-ros-base:
# Ubuntu 24.04 noble, Python 3.12, rclpy, common_interfaces, Fast DDS, colcon, ros2cli).
#
#   docker build -f docker/Dockerfile -t windtwin:jazzy .        (from the repository root)
#   docker compose -f docker/compose.yaml up                     (the twin over 7 containers)
#
# ROS comes from apt here (not from the PyPI wheels of the development venv). The Python
# packages windtwin pins (numpy 2.x: windtwin uses np.trapezoid, absent from noble's numpy
# 1.26) go into a venv created with --system-site-packages, so the venv sees apt's rclpy and
# messages while its own numpy/scipy shadow apt's. rclpy's generated message modules only
# use numpy array macros, no compiled numpy API table, so they work with numpy 2.
FROM ros:jazzy-ros-base

ARG DEBIAN_FRONTEND=noninteractive
SHELL ["/bin/bash", "-o", "pipefail", "-c"]

RUN apt-get update \
    && apt-get install -y --no-install-recommends python3-venv python3-pip \
    && rm -rf /var/lib/apt/lists/*

ENV WINDTWIN_HOME=/opt/windtwin
ENV VIRTUAL_ENV=${WINDTWIN_HOME}/venv
RUN python3 -m venv --system-site-packages "${VIRTUAL_ENV}"

# Pinned dependencies first (a layer that changes only when the locks do). The ros-jazzy-*
# wheels of requirements.lock are the PyPI build of ROS: apt provides ROS in this image.
COPY requirements.lock requirements-data.lock ${WINDTWIN_HOME}/src/
RUN grep -v '^ros-jazzy-' "${WINDTWIN_HOME}/src/requirements.lock" > /tmp/requirements.txt \
    && "${VIRTUAL_ENV}/bin/pip" install --no-cache-dir -r /tmp/requirements.txt \
    && "${VIRTUAL_ENV}/bin/pip" install --no-cache-dir --no-deps -r "${WINDTWIN_HOME}/src/requirements-data.lock" \
    && rm /tmp/requirements.txt

# The core package (no ROS inside it).
COPY pyproject.toml ${WINDTWIN_HOME}/src/
COPY src ${WINDTWIN_HOME}/src/src
RUN "${VIRTUAL_ENV}/bin/pip" install --no-cache-dir --no-deps "${WINDTWIN_HOME}/src"

# The compiled kernels and the default run's plan into root's cache (~/.cache/windtwin), as the
# Makefile's install step does: otherwise every container compiles numba's kernels and plans at
# its first start (about 25 s of CPU for the aero and rotor nodes, each in its own container).
# numba recompiles by itself on a host whose CPU differs from the build's.
RUN "${VIRTUAL_ENV}/bin/python" -m windtwin.cosim.warm_kernel

# The ROS package, built by colcon with the venv's interpreter so that its console scripts
# (windtwin_wind, windtwin_aero, ...) run in the venv and see windtwin and numpy 2.
COPY ros_ws/src ${WINDTWIN_HOME}/ws/src
WORKDIR ${WINDTWIN_HOME}/ws
RUN source /opt/ros/jazzy/setup.bash \
    && "${VIRTUAL_ENV}/bin/python" -m colcon build --merge-install --base-paths src \
         --event-handlers console_direct- \
    && rm -rf build log

COPY docker/entrypoint.sh /usr/local/bin/windtwin-entrypoint
RUN chmod 0755 /usr/local/bin/windtwin-entrypoint

# Discovery stays on this container's loopback unless the deployment says otherwise
# (compose.yaml sets SUBNET on its private network; docs/deployment.md explains).
ENV ROS_DOMAIN_ID=0 \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    PYTHONUNBUFFERED=1

RUN mkdir -p /bags
WORKDIR /bags
ENTRYPOINT ["/usr/local/bin/windtwin-entrypoint"]
CMD ["windtwin", "up", "--layout", "single"]
