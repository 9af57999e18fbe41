"""QoS helpers shared by the CLI and the bag recorder/player.

* ``adapted_qos``: the subscription profile ros2cli and rosbag2 choose from the
  publishers' offered profiles: RELIABLE only when every publisher is reliable (a
  reliable reader does not match a best-effort writer), TRANSIENT_LOCAL only when every
  publisher is transient-local (so latched data is received).
* conversions between rclpy ``QoSProfile`` and rosbags ``Qos`` (bag metadata).
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data, qos_profile_system_default)

#: ``--qos-profile`` names, as ros2cli accepts them.
PRESET_PROFILES = {
    "system_default": qos_profile_system_default,
    "sensor_data": qos_profile_sensor_data,
    "services_default": QoSProfile(depth=10),
    "parameters": QoSProfile(depth=1000),
    "parameter_events": QoSProfile(depth=1000),
    "action_status_default": QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    "default": QoSProfile(depth=10),
}
RELIABILITY_CHOICES = ("system_default", "reliable", "best_effort")
DURABILITY_CHOICES = ("system_default", "transient_local", "volatile")
HISTORY_CHOICES = ("system_default", "keep_last", "keep_all")


def adapted_qos(endpoints, depth: int = 10) -> QoSProfile:
    """Subscription QoS compatible with every endpoint in ``endpoints`` (TopicEndpointInfo)."""
    profiles = [e.qos_profile for e in endpoints]
    profile = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
    if not profiles:
        return profile
    if any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in profiles):
        profile.reliability = ReliabilityPolicy.BEST_EFFORT
    if all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles):
        profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return profile


def refused_by(requested: QoSProfile, endpoints) -> list[str]:
    """The policies of ``requested`` (a subscription's profile) that some publisher in
    ``endpoints`` does not offer -- DDS then does not match the two, and that
    publisher's messages never arrive: RELIABLE from a best-effort writer,
    TRANSIENT_LOCAL from a volatile one.  ``[]``: every publisher matches."""
    offered = [e.qos_profile for e in endpoints]
    refused = []
    if requested.reliability == ReliabilityPolicy.RELIABLE and any(
            p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered):
        refused.append("reliability")
    if requested.durability == DurabilityPolicy.TRANSIENT_LOCAL and any(
            p.durability == DurabilityPolicy.VOLATILE for p in offered):
        refused.append("durability")
    return refused


def apply_overrides(profile: QoSProfile, *, preset: str | None = None,
                    reliability: str | None = None, durability: str | None = None,
                    history: str | None = None, depth: int | None = None) -> QoSProfile:
    """The ``--qos-*`` options of ros2cli applied on top of ``profile``."""
    if preset:
        base = PRESET_PROFILES[preset]
        profile = QoSProfile(history=base.history, depth=base.depth,
                             reliability=base.reliability, durability=base.durability)
    if reliability:
        profile.reliability = ReliabilityPolicy[reliability.upper()]
    if durability:
        profile.durability = DurabilityPolicy[durability.upper()]
    if history:
        profile.history = HistoryPolicy[history.upper()]
    if depth is not None:
        profile.depth = depth
    return profile


def add_qos_arguments(parser, what: str) -> None:
    """The ``--qos-*`` options of ros2cli (``what``: 'subscribe' or 'publish')."""
    parser.add_argument("--qos-profile", choices=sorted(PRESET_PROFILES),
                        help=f"Quality of service preset profile to {what} with")
    parser.add_argument("--qos-depth", type=int, metavar="N",
                        help="Queue size setting to %s with (overrides depth value of "
                             "--qos-profile option)" % what)
    parser.add_argument("--qos-history", choices=HISTORY_CHOICES,
                        help=f"History of samples setting to {what} with")
    parser.add_argument("--qos-reliability", choices=RELIABILITY_CHOICES,
                        help=f"Quality of service reliability setting to {what} with "
                             "(default: adapted to the publishers, as ros2cli)")
    parser.add_argument("--qos-durability", choices=DURABILITY_CHOICES,
                        help=f"Quality of service durability setting to {what} with")


def profile_from_args(args, base: QoSProfile) -> QoSProfile:
    return apply_overrides(base, preset=args.qos_profile, reliability=args.qos_reliability,
                           durability=args.qos_durability, history=args.qos_history,
                           depth=args.qos_depth)


def _ns(duration) -> int:
    if isinstance(duration, Duration):
        return duration.nanoseconds
    return int(getattr(duration, "nanoseconds", 0))


def to_rosbags(profile: QoSProfile):
    """rclpy QoSProfile -> rosbags ``Qos`` (the bag's offered_qos_profiles)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def time(duration) -> QosTime:
        ns = _ns(duration)
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    def enum(cls, value, fallback):
        try:
            return cls[value.name]
        except (KeyError, AttributeError):
            return fallback

    return Qos(
        history=enum(QosHistory, profile.history, QosHistory.UNKNOWN),
        depth=int(profile.depth),
        reliability=enum(QosReliability, profile.reliability, QosReliability.UNKNOWN),
        durability=enum(QosDurability, profile.durability, QosDurability.UNKNOWN),
        deadline=time(profile.deadline),
        lifespan=time(profile.lifespan),
        liveliness=enum(QosLiveliness, profile.liveliness, QosLiveliness.UNKNOWN),
        liveliness_lease_duration=time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def playback_qos(recorded_profiles, depth: int = 100) -> QoSProfile:
    """Publisher QoS for replaying a topic recorded with ``recorded_profiles`` (rosbags Qos).

    Like rosbag2: best effort only when every recorded publisher was best effort,
    transient-local only when every one was transient-local; else reliable/volatile.
    """
    profile = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
    names_rel = [getattr(q.reliability, "name", "") for q in recorded_profiles]
    names_dur = [getattr(q.durability, "name", "") for q in recorded_profiles]
    if names_rel and all(n == "BEST_EFFORT" for n in names_rel):
        profile.reliability = ReliabilityPolicy.BEST_EFFORT
    if names_dur and all(n == "TRANSIENT_LOCAL" for n in names_dur):
        profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return profile


def describe(profile: QoSProfile, indent: str = "  ") -> str:
    """The QoS block of ``ros2 topic info -v``."""
    def policy(value) -> str:
        return getattr(value, "name", str(value))

    def duration(value) -> str:
        ns = _ns(value)
        return "Infinite" if ns in (0, 0x7FFFFFFFFFFFFFFF) or ns >= 9223372036854775807 \
            else f"{ns} nanoseconds"

    history = policy(profile.history)
    depth = f" ({profile.depth})" if history == "KEEP_LAST" else ""
    lines = [
        f"Reliability: {policy(profile.reliability)}",
        f"History (Depth): {history}{depth}" if history != "UNKNOWN" else "History (Depth): UNKNOWN",
        f"Durability: {policy(profile.durability)}",
        f"Lifespan: {duration(profile.lifespan)}",
        f"Deadline: {duration(profile.deadline)}",
        f"Liveliness: {policy(profile.liveliness)}",
        f"Liveliness lease duration: {duration(profile.liveliness_lease_duration)}",
    ]
    return "\n".join(indent + line for line in lines)

