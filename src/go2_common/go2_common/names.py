"""Names of the topics, services and frames that more than one node uses (ROS-free; one
home each).

**Topics.** The stack's own topics are *relative* names: a node resolves them in its
namespace, and bringup starts every node in ``DEFAULT_NAMESPACE`` (``--namespace``), so
that ``lowcmd`` is ``/go2/lowcmd``. That keeps the simulated stack off the Go2's own ROS 2
topics (``/lowcmd``, ``/lowstate``, ``/api/...``) on a shared network. Against the Go2's
interface the low-level pair is remapped onto the robot's names (``ROBOT_REMAPS``, the
documented remap: ``--ros-args -r lowcmd:=/lowcmd -r lowstate:=/lowstate``).

A few names are global by ROS convention and stay absolute: ``/tf`` and ``/tf_static``
(tf2), ``/clock`` (ROS time), ``/diagnostics`` and ``/diagnostics_agg`` (diagnostic_aggregator), and the two that
RViz's and Foxglove's robot-model displays read by default, ``/robot_description`` and
``/joint_states``. A second robot on one graph remaps those with absolute rules, e.g.
``-r /joint_states:=/go2b/joint_states`` (docs/architecture.md, "Names").

**Frames** follow REP 105: ``odom`` (the estimator's drifting world frame) ->
``base_link`` (the Go2's base: x forward, y left, z up); the simulator's ground truth has
frames of its own, ``world`` -> ``base_link_gt``, so that it never mixes with the
estimate in /tf.
"""

from __future__ import annotations

#: The namespace bringup starts the stack's nodes in.
DEFAULT_NAMESPACE = "/go2"

# -- the stack's topics (relative) ---------------------------------------------------
LOWCMD = "lowcmd"                       #: LLC -> motors (go2_msgs or unitree_go LowCmd)
LOWSTATE = "lowstate"                   #: motors + IMU -> estimator (LowState)
STATE_ESTIMATE = "state_estimate"       #: estimator -> CCMPC (EstimatedState, 500 Hz)
ODOM = "odom"                           #: the estimate for observers (nav_msgs/Odometry)
CONTROLLER_STATUS = "controller/status"  #: the LLC's phase, latched (std_msgs/String)
CMD_VEL = "cmd_vel"                     #: the velocity command (geometry_msgs/Twist)
MPC_OUTPUT = "ccmpc/output"             #: CCMPC -> LLC and policy (MpcOutput)
MPC_MARKERS = "ccmpc/markers"           #: GRF arrows, footholds, CoM path (MarkerArray)
POLICY_ACTION = "policy/action"         #: policy -> LLC (PolicyAction, 50 Hz)
#: The LLC's relay of the policy's inputs at the policy's rate (state_estimator_node):
#: the LowState of each policy tick, and the MPC outputs the policy may use at it.
POLICY_INPUT_LOWSTATE = "policy/input/lowstate"
POLICY_INPUT_MPC_OUTPUT = "policy/input/ccmpc_output"
GROUND_TRUTH = "sim/ground_truth"       #: the simulator's base pose and twist (Odometry)
SIM_PUSH = "sim/push"                   #: a push as a topic (geometry_msgs/WrenchStamped)
SIM_APPLY_PUSH = "sim/apply_push"       #: services of the simulator (go2_msgs/srv)
SIM_SET_PAYLOAD = "sim/set_payload"
SIM_SET_FRICTION = "sim/set_friction"

# -- global by ROS convention (absolute) ---------------------------------------------
TF = "/tf"
TF_STATIC = "/tf_static"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
DIAGNOSTICS_AGG = "/diagnostics_agg"  #: go2_tools' stand-in for diagnostic_aggregator
ROBOT_DESCRIPTION = "/robot_description"
JOINT_STATES = "/joint_states"

#: Remaps of the low-level pair onto the Go2's own topic names (ROS ``/lowcmd`` is DDS
#: ``rt/lowcmd``): for the LLC against the robot and for whatever plays the robot.
ROBOT_REMAPS = {LOWCMD: "/lowcmd", LOWSTATE: "/lowstate"}

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
WORLD_FRAME = "world"
GROUND_TRUTH_BASE_FRAME = "base_link_gt"


def normalize_namespace(namespace: str) -> str:
    """``namespace`` as ROS writes it: ``""`` or ``"/"`` -> ``"/"``, ``"go2/"`` -> ``"/go2"``.

    Raises ValueError for a name ROS would refuse (empty tokens, characters other than
    letters, digits and ``_``, a token that starts with a digit)."""
    tokens = [t for t in namespace.strip().strip("/").split("/")] if namespace.strip("/ ") else []
    for token in tokens:
        if not token or not token.replace("_", "a").isalnum() or not token.isascii() or token[0].isdigit():
            raise ValueError(f"invalid ROS namespace {namespace!r}: tokens are letters, digits and '_', "
                             "not starting with a digit")
    return "/" + "/".join(tokens)


def qualified(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """The absolute name that relative ``name`` has in ``namespace`` (absolute names are
    returned as they are): ``qualified("lowcmd") == "/go2/lowcmd"``."""
    if name.startswith("/"):
        return name
    namespace = normalize_namespace(namespace)
    return f"{namespace.rstrip('/')}/{name}"


def resolve(name: str, namespace: str = DEFAULT_NAMESPACE, remaps: dict[str, str] | None = None) -> str:
    """The absolute name of ``name`` in a node of ``namespace`` with the ``remaps`` rules
    (``{from: to}``, either side relative or absolute), as ROS resolves it."""
    full = qualified(name, namespace)
    for source, target in (remaps or {}).items():
        if qualified(source, namespace) == full:
            return qualified(target, namespace)
    return full


#: Topics whose name tells in which namespace a recording's stack ran (multi-token
#: names of the stack that no Unitree topic has).
_NAMESPACE_ANCHORS = (MPC_OUTPUT, CONTROLLER_STATUS, GROUND_TRUTH, POLICY_ACTION)


def recorded_namespace(topics) -> str | None:
    """The namespace of the stack whose ``topics`` (absolute names, e.g. a bag's) these
    are, from where one of its own topics lies; None if none of them is there."""
    for anchor in _NAMESPACE_ANCHORS:
        for topic in topics:
            if topic == "/" + anchor:
                return "/"
            if topic.endswith("/" + anchor):
                return topic[: -len(anchor) - 1]
    return None


def recorded_topic(topics, name: str) -> str:
    """The absolute name under which relative ``name`` lies among ``topics`` (a bag's):
    in the recording's namespace, else on the Go2's own name (``ROBOT_REMAPS``, a
    robot-mode recording). Where neither is there: its name in the default namespace,
    for the error message."""
    topics = set(topics)
    namespace = recorded_namespace(topics) or DEFAULT_NAMESPACE
    full = qualified(name, namespace)
    if full not in topics and ROBOT_REMAPS.get(name) in topics:
        return ROBOT_REMAPS[name]
    return full
