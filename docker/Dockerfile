# The full-ROS path: ROS 2 Jazzy (ros-base) from the official image, where the real `ros2 run`,
# `ros2 launch`, `ros2 bag` and `ros2 topic` work. The steps are the venv path's (`make setup`),
# with ROS taken from the image's apt packages instead of the CPython 3.11 wheels:
#   ROS_WHEELS=0           -> requirements-ros.txt is skipped (rclpy, messages, Fast DDS from apt)
#   VENV_FLAGS=--system-site-packages -> the venv sees /opt/ros/jazzy's Python packages
#   PYTHON=python3         -> Ubuntu 24.04's Python 3.12
# Build (from the repository root):  docker build -f docker/Dockerfile -t gail-footstep .
# Run:                               docker run --rm -it gail-footstep ros2 run sim_bridge sim_node
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-venv python3-dev build-essential make util-linux nodejs npm \
      ros-jazzy-rmw-fastrtps-cpp \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY requirements.txt requirements-ros.txt requirements-ray.txt Makefile ./
# torch 2.13.0 CPU build (PyPI's default torch wheel is a multi-GB CUDA build).
RUN python3 -m venv --system-site-packages .venv \
    && .venv/bin/pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu \
    && .venv/bin/pip install --no-cache-dir -r requirements.txt -r requirements-ray.txt \
    && touch .venv/.requirements.stamp
COPY . .
RUN source /opt/ros/jazzy/setup.bash \
    && make setup ROS_WHEELS=0 VENV_FLAGS=--system-site-packages PYTHON=python3 \
    && echo 'source /opt/ros/jazzy/setup.bash && source /ws/ros2_ws/install/setup.bash' >> /root/.bashrc

ENV RMW_IMPLEMENTATION=rmw_fastrtps_cpp
ENTRYPOINT ["/bin/bash", "-c", "source /opt/ros/jazzy/setup.bash && source /ws/ros2_ws/install/setup.bash && exec \"$@\"", "--"]
CMD ["ros2", "run", "sim_bridge", "sim_node"]
