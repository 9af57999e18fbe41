# The Go2 stack as `python3 scripts/bringup.py` sets it up (ROS 2 Jazzy from the PyPI wheels,
# no native ROS), plus OSMesa for offscreen rendering. Build from the repository root:
#   podman build -f docker/Dockerfile -t go2-stack .      (or: docker build ...)
# See docker/README.md.

# Any Debian bookworm image. The default is the one docker/prove.sh makes with debootstrap
# (no registry is reachable on the development VM); where Docker Hub is reachable,
# --build-arg BASE_IMAGE=debian:bookworm works the same.
ARG BASE_IMAGE=localhost/go2-debian:bookworm

# Optional local additions (docker/extra/README.md), bind-mounted during the set-up only
# so that they never become a layer of the image.
FROM scratch AS extra
COPY docker/extra/ /

FROM ${BASE_IMAGE}

# python3-venv: the set-up makes .venv/; python3-dev, g++, make, cmake: colcon builds the
# message packages (C/C++ type support, Python extensions) and pip builds evdev from its
# sdist; libosmesa6: MUJOCO_GL=osmesa rendering (--render, the render test); procps: ps for
# scripts/profile_stack.py.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        ca-certificates python3 python3-venv python3-dev g++ make cmake libosmesa6 procps \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/go2
# The repository, folder by folder (docker/ itself, training/ and .git are not needed;
# .dockerignore keeps generated folders out of the context).
COPY LICENSE README.md pytest.ini ./
COPY bin/ bin/
COPY config/ config/
COPY data/ data/
COPY docs/ docs/
COPY requirements/ requirements/
COPY results/ results/
COPY scripts/ scripts/
COPY src/ src/
COPY tests/ tests/

# The pinned torch is the CPU build: from this extra index (empty: only PyPI and
# docker/extra/wheels; PyPI's own torch 2.13.0 is the multi-GB CUDA build).
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu

# The project's own set-up at build time (venv, pinned dependencies, colcon build), so that
# a container starts within a second. nice: it yields the CPU to other work on the machine.
RUN --mount=type=bind,from=extra,target=/tmp/extra \
    set -eu; \
    if ls /tmp/extra/ca-certificates/*.crt >/dev/null 2>&1; then \
        cat /etc/ssl/certs/ca-certificates.crt /tmp/extra/ca-certificates/*.crt > /tmp/ca.pem; \
        export PIP_CERT=/tmp/ca.pem; \
    fi; \
    if [ -d /tmp/extra/wheels ]; then export PIP_FIND_LINKS=/tmp/extra/wheels; fi; \
    if [ -n "$TORCH_INDEX_URL" ]; then export PIP_EXTRA_INDEX_URL="$TORCH_INDEX_URL"; fi; \
    PIP_NO_CACHE_DIR=1 nice -n 10 python3 scripts/bringup.py --setup-only; \
    rm -f /tmp/ca.pem

# Headless rendering; the Foxglove WebSocket of `bringup.py --foxglove 8765`.
ENV MUJOCO_GL=osmesa
EXPOSE 8765

# The simulated stack (controller ours, 20 s); options follow the image name, e.g.
#   podman run --rm -it -p 8765:8765 go2-stack python3 scripts/bringup.py --foxglove 8765
CMD ["python3", "scripts/bringup.py"]
