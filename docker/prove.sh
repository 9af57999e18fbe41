#!/usr/bin/env bash
# Proof that docker/Dockerfile builds and runs, on a Debian 12 machine without a container
# registry or a Docker daemon: podman/buildah from Debian, the base image made with
# debootstrap. Runs as root, from scratch and idempotently (a second run reuses the base
# image and the build cache):
#   1. installs podman, buildah, debootstrap, runc where missing;
#   2. debootstraps Debian bookworm (minbase) and imports it as localhost/go2-debian:bookworm,
#      unless that image exists;
#   3. builds docker/Dockerfile FROM it as localhost/go2-stack:latest;
#   4. in the container: bringup.py --controller mpc_pd --duration 5 (exit 0, summary printed),
#      the go2_common unit tests, two node tests (rclpy name rules; messages over real DDS
#      between processes) and the OSMesa render test (it must pass, not skip);
#   5. runs the stack with --foxglove 8765 published on a host port and checks from the host
#      that the Foxglove WebSocket answers the handshake;
#   6. runs the stack with --network host --ipc host and reads its graph from a second such
#      container (as a ROS tool on the host would).
# Usage: sudo docker/prove.sh        (logs: $GO2_DOCKER_WORK/logs, default /var/tmp/go2-docker)
set -euo pipefail

REPO="$(cd "$(dirname "$0")/.." && pwd)"
WORK="${GO2_DOCKER_WORK:-/var/tmp/go2-docker}"   # rootfs and logs: outside the repository
BASE_IMAGE="${GO2_BASE_IMAGE:-localhost/go2-debian:bookworm}"
IMAGE="${GO2_IMAGE:-localhost/go2-stack:latest}"
MIRROR="${GO2_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
FOXGLOVE_HOST_PORT="${GO2_FOXGLOVE_HOST_PORT:-18765}"
ROS_GRAPH_DOMAIN="${GO2_ROS_GRAPH_DOMAIN:-37}"   # step 6 shares the host network: a domain of its own
LOGS="$WORK/logs"
mkdir -p "$LOGS"
cd "$REPO"

T0=$SECONDS
declare -a TIMINGS=()
step() { echo; echo "=== $* ($(date -u +%H:%M:%S) UTC)"; STEP_T=$SECONDS; STEP_NAME="$*"; }
done_step() { local dt=$((SECONDS - STEP_T)); TIMINGS+=("$(printf '%4d s  %s' "$dt" "$STEP_NAME")"); echo "--- ok: $STEP_NAME (${dt} s)"; }
fail() { echo "FAILED: $*" >&2; exit 1; }

[ "$(id -u)" = 0 ] || fail "run as root (apt-get, debootstrap and rootful podman)"
echo "go2 docker proof: $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) CPU cores, $(. /etc/os-release; echo "$PRETTY_NAME")"

# Options of every `podman run`, each one for a reason found on the development VM
# (override all with GO2_PODMAN_RUN_OPTS):
#  --runtime runc: crun (podman's default) refuses this VM's hybrid cgroup v1/v2 layout
#    ("cgroups in hybrid mode not supported");
#  --ulimit nofile/nproc: podman asks for rlimits above the VM's hard limits, which the VM
#    (no CAP_SYS_RESOURCE) refuses ("setrlimit RLIMIT_NOFILE: Operation not permitted");
NOFILE="$(ulimit -Hn)"
VM_OPTS=(${GO2_PODMAN_RUN_OPTS:---runtime runc --ulimit nofile=$NOFILE:$NOFILE --ulimit nproc=32768:32768})
# --shm-size: headroom for Fast DDS's shared-memory transport (podman's default is 64 MB);
# not with --ipc host (step 6), where /dev/shm is the host's.
RUN_OPTS=("${VM_OPTS[@]}" --shm-size 1g)

# ----------------------------------------------------------------------------- 1. tools
step "1. container tools"
missing=()
for tool in podman:podman buildah:buildah debootstrap:debootstrap runc:runc curl:curl; do
    command -v "${tool%%:*}" >/dev/null || missing+=("${tool##*:}")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >"$LOGS/apt.log"
fi
echo "podman $(podman version --format '{{.Client.Version}}'), buildah $(buildah version | awk '/^Version/{print $2}'), storage driver $(podman info --format '{{.Store.GraphDriverName}}')"
done_step

# ----------------------------------------------------------------------------- 2. base image
step "2. base image $BASE_IMAGE"
if podman image exists "$BASE_IMAGE"; then
    echo "already imported: $(podman image inspect --format '{{.Id}}' "$BASE_IMAGE" | cut -c1-12)"
else
    ROOTFS="$WORK/rootfs"
    rm -rf "$ROOTFS"   # a debootstrap that stopped half-way cannot be resumed
    echo "debootstrap --variant=minbase bookworm $ROOTFS $MIRROR (log: $LOGS/debootstrap.log)"
    nice -n 10 debootstrap --variant=minbase bookworm "$ROOTFS" "$MIRROR" >"$LOGS/debootstrap.log" 2>&1 \
        || { tail -20 "$LOGS/debootstrap.log"; fail "debootstrap"; }
    rm -rf "$ROOTFS"/var/cache/apt/archives/*.deb "$ROOTFS"/var/lib/apt/lists/*
    tar -C "$ROOTFS" --numeric-owner -c . | podman import --change 'CMD ["/bin/bash"]' - "$BASE_IMAGE" >/dev/null
    rm -rf "$ROOTFS"
fi
podman image ls "$BASE_IMAGE"
done_step

# ----------------------------------------------------------------------------- 3. image build
step "3. podman build -f docker/Dockerfile -t $IMAGE"
# Local additions to the build (docker/extra/README.md): this machine has the CPU wheel of
# the pinned torch on disk (download.pytorch.org is not reachable from it), and its HTTPS
# goes through a TLS-intercepting proxy whose CA pip must trust.
TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
shopt -s nullglob
wheels=(/opt/wheels/torch-2.13.0+cpu-*.whl)
cas=(/usr/local/share/ca-certificates/*.crt)
shopt -u nullglob
if [ ${#wheels[@]} -gt 0 ]; then
    mkdir -p docker/extra/wheels && cp -u "${wheels[@]}" docker/extra/wheels/
    TORCH_INDEX_URL=""
    echo "docker/extra/wheels: $(cd docker/extra/wheels && ls)"
fi
if [ ${#cas[@]} -gt 0 ]; then
    mkdir -p docker/extra/ca-certificates && cp -u "${cas[@]}" docker/extra/ca-certificates/
    echo "docker/extra/ca-certificates: $(cd docker/extra/ca-certificates && ls | tr '\n' ' ')"
fi
# --isolation chroot: RUN steps without an OCI runtime (runc/crun need the run options
# above, which `build` does not pass to every step).
nice -n 10 podman build --isolation chroot -f docker/Dockerfile -t "$IMAGE" \
    --build-arg BASE_IMAGE="$BASE_IMAGE" --build-arg TORCH_INDEX_URL="$TORCH_INDEX_URL" . \
    >"$LOGS/build.log" 2>&1 || { tail -40 "$LOGS/build.log"; fail "podman build (log: $LOGS/build.log)"; }
grep -E '^\[setup\]' "$LOGS/build.log" || true
tail -4 "$LOGS/build.log"
podman image ls "$IMAGE"
done_step

# ----------------------------------------------------------------------------- 4. in the container
run_in() { nice -n 10 podman run --rm "${RUN_OPTS[@]}" "$IMAGE" "$@"; }
# in_container LOG CMD...: runs CMD in a fresh container, output to LOG; returns its status.
in_container() { local log="$LOGS/$1"; shift; echo "\$ podman run ... $IMAGE $*"; run_in "$@" >"$log" 2>&1; }

step "4a. bringup.py --controller mpc_pd --duration 5"
rc=0; in_container bringup.log python3 scripts/bringup.py --controller mpc_pd --duration 5 || rc=$?
grep -v '^\[' "$LOGS/bringup.log" || true     # the summary (node output has [node] prefixes)
echo "exit code $rc"
[ "$rc" = 0 ] || { tail -30 "$LOGS/bringup.log"; fail "bringup exit code $rc"; }
grep -q "The Go2 stood up and started locomotion" "$LOGS/bringup.log" || fail "no summary in the bringup output"
done_step

# run_test LOG PYTEST-ARGS...: scripts/test.py in the container; prints pytest's last lines.
run_test() {
    local log="$1"; shift; local rc=0
    in_container "$log" python3 scripts/test.py "$@" -p no:cacheprovider || rc=$?
    tail -4 "$LOGS/$log"
    [ "$rc" = 0 ] || fail "scripts/test.py $* (exit code $rc, log: $LOGS/$log)"
}

step "4b. tests/unit/go2_common"
run_test test_go2_common.log tests/unit/go2_common -q
done_step

step "4c. tests/nodes/test_namespaces.py (the stack's name rules against rclpy)"
run_test test_namespaces.log tests/nodes/test_namespaces.py -q
done_step

step "4d. tests/nodes/test_msgs_roundtrip.py (real DDS between separate processes)"
run_test test_msgs_roundtrip.log tests/nodes/test_msgs_roundtrip.py -q
done_step

step "4e. tests/unit/sim_bridge_node/test_video.py (OSMesa offscreen render: must pass, not skip)"
run_test test_video.log tests/unit/sim_bridge_node/test_video.py -q -rs
grep -qi "skipped" "$LOGS/test_video.log" && fail "the render test skipped (no OSMesa in the image?)"
grep -q " passed" "$LOGS/test_video.log" || fail "the render test did not pass"
done_step

# ----------------------------------------------------------------------------- 5. Foxglove port
step "5. Foxglove WebSocket: -p $FOXGLOVE_HOST_PORT:8765, bringup.py --foxglove 8765"
name="go2-prove-foxglove-$$"
nice -n 10 podman run -d --name "$name" "${RUN_OPTS[@]}" -p "$FOXGLOVE_HOST_PORT:8765" "$IMAGE" \
    python3 scripts/bringup.py --controller mpc_pd --duration 60 --foxglove 8765 >/dev/null
trap 'podman rm -f "$name" >/dev/null 2>&1 || true' EXIT
answer=""
for _ in $(seq 1 90); do
    answer="$(curl -s -m 3 -i -o - http://127.0.0.1:$FOXGLOVE_HOST_PORT/ \
        -H 'Connection: Upgrade' -H 'Upgrade: websocket' -H 'Sec-WebSocket-Version: 13' \
        -H 'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==' -H 'Sec-WebSocket-Protocol: foxglove.sdk.v1' \
        2>/dev/null | head -1 | tr -d '\r' || true)"
    case "$answer" in *" 101"*) break ;; esac
    sleep 1
done
podman logs "$name" >"$LOGS/foxglove.log" 2>&1 || true
grep -m1 "Foxglove WebSocket server" "$LOGS/foxglove.log" || true
podman rm -f "$name" >/dev/null
echo "host: ws://127.0.0.1:$FOXGLOVE_HOST_PORT -> ${answer:-no answer}"
case "$answer" in *" 101"*) ;; *) fail "the Foxglove port did not answer the WebSocket handshake" ;; esac
done_step

# ----------------------------------------------------------------------------- 6. ROS graph
step "6. ROS graph across containers: --network host --ipc host, ROS_DOMAIN_ID=$ROS_GRAPH_DOMAIN"
# One container runs the stack, a second one (a stand-in for a ROS tool on the host: the same
# network and IPC namespaces as the host) lists its nodes and reads a topic.
graph=("${VM_OPTS[@]}" --network host --ipc host -e ROS_DOMAIN_ID="$ROS_GRAPH_DOMAIN")
stack="go2-prove-graph-$$"
nice -n 10 podman run -d --name "$stack" "${graph[@]}" "$IMAGE" \
    python3 scripts/bringup.py --controller mpc_pd --duration 60 >/dev/null
trap 'podman rm -f "$stack" >/dev/null 2>&1 || true' EXIT
rc=0
nice -n 10 podman run --rm "${graph[@]}" "$IMAGE" bash -c '
    for _ in $(seq 1 60); do
        nodes="$(timeout 20 bin/ros2 node list 2>/dev/null || true)"
        case "$nodes" in *"/go2/ccmpc"*) break ;; esac
        sleep 2
    done
    echo "$nodes"
    timeout 60 bin/ros2 topic echo --once /go2/controller/status' >"$LOGS/ros_graph.log" 2>&1 || rc=$?
podman logs "$stack" >"$LOGS/ros_graph_stack.log" 2>&1 || true
podman rm -f "$stack" >/dev/null
cat "$LOGS/ros_graph.log"
[ "$rc" = 0 ] || fail "the second container did not read the stack's topic (exit code $rc)"
grep -q "/go2/sim_bridge" "$LOGS/ros_graph.log" || fail "the second container did not see /go2/sim_bridge"
done_step

echo
echo "=== all steps passed in $((SECONDS - T0)) s:"
printf '%s\n' "${TIMINGS[@]}"
