"""``python3 scripts/teleop.py``: drive the Go2 from a keyboard (or a gamepad) -- /cmd_vel
with acceleration limits, and the LLC's operator services.

Keys (shown at start and with ``h``)::

    w / Up      faster forwards        s / Down    faster backwards
    a / Left    faster to the left     d / Right   faster to the right
    q           turn left faster       e           turn right faster
    space       stop (target 0)
    1 stand up  2 walk (start locomotion)  0 damp  r reset  x e-stop (latched)  y re-arm
    h help      Esc / Ctrl-C quit (sends a zero command, at once, not ramped)

Each key press moves the *target* velocity by one step; the published command follows
the target at most ``TeleopConfig.accel`` per second (so a key never jerks the robot),
at ``rate_hz``.  The target is clipped to ``max_velocity``.

A gamepad (``--gamepad``, needs the ``evdev`` package and a /dev/input device): left stick
forward/sideways, right stick turn (the stick is the target, with the same limits); A
stand up, Start walk, B damp, Select e-stop.

Robot mode: ``--network-interface IFACE --domain-id N`` join the robot's DDS graph, as
``bringup.py --robot go2`` does.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import select
import sys
import termios
import time
import tty

#: Operator services of the LLC (state_estimator_node): key -> service name.
SERVICE_KEYS = {"1": "stand_up", "2": "start_locomotion", "0": "damp", "r": "reset",
                "x": "e_stop", "y": "rearm"}
#: Velocity keys -> (axis, sign); axis 0 vx, 1 vy, 2 wz.
VELOCITY_KEYS = {"w": (0, 1), "UP": (0, 1), "s": (0, -1), "DOWN": (0, -1),
                 "a": (1, 1), "LEFT": (1, 1), "d": (1, -1), "RIGHT": (1, -1),
                 "q": (2, 1), "e": (2, -1)}
_ARROWS = {"\x1b[A": "UP", "\x1b[B": "DOWN", "\x1b[C": "RIGHT", "\x1b[D": "LEFT"}
HELP = __doc__.split("::", 1)[1].split("Each key", 1)[0].rstrip()


@dataclasses.dataclass
class TeleopConfig:
    #: Target change per key press: vx, vy (m/s), wz (rad/s).
    step: tuple[float, float, float] = (0.1, 0.1, 0.2)
    #: Largest |target| per axis (m/s, m/s, rad/s): within the policies' training range.
    max_velocity: tuple[float, float, float] = (1.0, 0.5, 1.0)
    #: Largest rate of change of the published command: m/s^2, m/s^2, rad/s^2.
    accel: tuple[float, float, float] = (0.5, 0.5, 1.0)
    #: /cmd_vel rate, Hz.
    rate_hz: float = 20.0

    def __post_init__(self) -> None:
        for name in ("step", "max_velocity", "accel"):
            if len(getattr(self, name)) != 3 or not all(v > 0 for v in getattr(self, name)):
                raise ValueError(f"{name} must be three positive numbers")
        if not self.rate_hz > 0:
            raise ValueError("rate_hz must be > 0")


class TeleopState:
    """Target and published velocity (vx, vy, wz), without I/O."""

    def __init__(self, config: TeleopConfig | None = None) -> None:
        self.config = config or TeleopConfig()
        self.target = [0.0, 0.0, 0.0]
        self.command = [0.0, 0.0, 0.0]

    def press(self, key: str) -> bool:
        """Apply a velocity key (or space); False if ``key`` is none of them."""
        if key == " ":
            self.target = [0.0, 0.0, 0.0]
            return True
        if key not in VELOCITY_KEYS:
            return False
        axis, sign = VELOCITY_KEYS[key]
        self.set_target_axis(axis, self.target[axis] + sign * self.config.step[axis])
        return True

    def set_target_axis(self, axis: int, value: float) -> None:
        limit = self.config.max_velocity[axis]
        self.target[axis] = round(min(max(value, -limit), limit), 6)

    def advance(self, dt: float) -> list[float]:
        """Move the command towards the target by at most ``accel * dt``; the new command."""
        for i in range(3):
            max_change = self.config.accel[i] * dt
            delta = self.target[i] - self.command[i]
            self.command[i] += math.copysign(min(abs(delta), max_change), delta)
        return list(self.command)


def gamepad_target(axes: dict[str, float], config: TeleopConfig, dead_zone: float = 0.08) -> list[float]:
    """Target (vx, vy, wz) of stick positions in [-1, 1] (``ABS_Y`` up = -1, as evdev
    reports it; ``ABS_X`` right = +1; ``ABS_RX`` right = +1), with a dead zone."""
    def stick(name: str) -> float:
        value = axes.get(name, 0.0)
        return 0.0 if abs(value) < dead_zone else value

    vmax = config.max_velocity
    return [-stick("ABS_Y") * vmax[0], -stick("ABS_X") * vmax[1], -stick("ABS_RX") * vmax[2]]


def read_key(fd: int, timeout_s: float) -> str | None:
    """One key from a terminal in raw mode (arrows as "UP" ...), or None after ``timeout_s``."""
    ready, _, _ = select.select([fd], [], [], timeout_s)
    if not ready:
        return None
    data = os.read(fd, 1).decode(errors="replace")
    if data != "\x1b":
        return data
    # An arrow is ESC [ A..D, its bytes possibly split across reads; ESC alone is Esc.
    while len(data) < 3 and select.select([fd], [], [], 0.05)[0]:
        data += os.read(fd, 1).decode(errors="replace")
        if data[1] != "[":
            break
    return _ARROWS.get(data, "ESC" if data == "\x1b" else None)


class _Gamepad:
    """The first evdev device with sticks, read without blocking."""

    def __init__(self) -> None:
        try:
            import evdev  # noqa: PLC0415
        except ImportError:
            raise SystemExit("teleop: --gamepad needs the evdev package (pip install evdev)") from None
        self._ecodes = evdev.ecodes
        devices = [evdev.InputDevice(path) for path in evdev.list_devices()]
        pads = [d for d in devices if evdev.ecodes.EV_ABS in d.capabilities()]
        if not pads:
            raise SystemExit("teleop: no gamepad found under /dev/input (is it connected, and may "
                             "this user read /dev/input/event*?)")
        self.device = pads[0]
        self.axes: dict[str, float] = {}
        self.buttons: list[str] = []

    def poll(self) -> None:
        ecodes = self._ecodes
        try:
            events = list(self.device.read())
        except BlockingIOError:
            return
        for event in events:
            if event.type == ecodes.EV_ABS:
                name = ecodes.ABS.get(event.code)
                info = self.device.absinfo(event.code)
                span = max(info.max - info.min, 1)
                self.axes[name] = 2.0 * (event.value - info.min) / span - 1.0
            elif event.type == ecodes.EV_KEY and event.value == 1:
                names = ecodes.BTN.get(event.code) or ecodes.KEY.get(event.code)
                self.buttons.extend(names if isinstance(names, list) else [names])


#: Gamepad buttons -> LLC services.
GAMEPAD_BUTTONS = {"BTN_SOUTH": "stand_up", "BTN_A": "stand_up", "BTN_START": "start_locomotion",
                   "BTN_EAST": "damp", "BTN_B": "damp", "BTN_SELECT": "e_stop"}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="teleop.py", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=HELP)
    p.add_argument("--gamepad", action="store_true", help="read a gamepad (evdev) instead of the keyboard")
    p.add_argument("--network-interface", metavar="IFACE", default=None,
                   help="robot mode: join the robot's DDS graph on this interface (with --domain-id)")
    p.add_argument("--domain-id", type=int, default=None, metavar="N", help="DDS domain (ROS_DOMAIN_ID)")
    p.add_argument("--namespace", default=None, metavar="NS",
                   help="the stack's ROS namespace, as bringup's --namespace (default: /go2)")
    p.add_argument("--llc", default="state_estimator",
                   help="node whose operator services to call (relative names are in --namespace)")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from go2_common.names import DEFAULT_NAMESPACE, normalize_namespace  # noqa: PLC0415

    try:
        args.namespace = normalize_namespace(DEFAULT_NAMESPACE if args.namespace is None else args.namespace)
    except ValueError as exc:
        parser.error(str(exc))
    if args.network_interface is not None:
        from pathlib import Path  # noqa: PLC0415

        from go2_common.robot_network import NetworkInterfaceError, robot_environment  # noqa: PLC0415

        try:
            os.environ.update(robot_environment(args.network_interface, args.domain_id or 0,
                                                Path("/tmp") / f"go2_teleop_{os.getpid()}"))
        except (NetworkInterfaceError, ValueError) as exc:
            print(f"teleop: {exc}", file=sys.stderr)
            return 2
    elif args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    gamepad = _Gamepad() if args.gamepad else None
    if gamepad is None and not os.isatty(sys.stdin.fileno()):
        print("teleop: the keyboard needs a terminal (stdin is not one); or use --gamepad", file=sys.stderr)
        return 2
    return _run(args, gamepad)


def _run(args, gamepad) -> int:
    import rclpy  # noqa: PLC0415
    from geometry_msgs.msg import Twist  # noqa: PLC0415
    from rclpy.duration import Duration  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415
    from std_msgs.msg import String  # noqa: PLC0415
    from std_srvs.srv import Trigger  # noqa: PLC0415

    from go2_common.names import CMD_VEL, CONTROLLER_STATUS  # noqa: PLC0415
    from go2_common.ros_support import COMMAND_QOS, STATUS_LOG_QOS  # noqa: PLC0415

    config = TeleopConfig()
    state = TeleopState(config)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("teleop", namespace=args.namespace)
    publisher = node.create_publisher(Twist, CMD_VEL, COMMAND_QOS)
    clients = {name: node.create_client(Trigger, f"{args.llc}/{name}") for name in set(SERVICE_KEYS.values())}
    statuses: list[str] = []
    node.create_subscription(String, CONTROLLER_STATUS, lambda m: statuses.append(m.data), STATUS_LOG_QOS)
    pending: list = []
    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd) if gamepad is None else None

    def say(text: str) -> None:
        sys.stdout.write("\r\x1b[K" + text + "\r\n")
        sys.stdout.flush()

    def call(name: str) -> None:
        if not clients[name].service_is_ready():
            say(f"{node.resolve_service_name(clients[name].srv_name)}: no such service (is the stack up, on this domain?)")
            return
        pending.append((name, clients[name].call_async(Trigger.Request())))

    def publish(command) -> None:
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = (float(c) for c in command)
        publisher.publish(msg)

    try:
        if saved is not None:
            tty.setcbreak(fd)
        say("teleop: publishing %s at %g Hz; keys:\r\n%s"
            % (node.resolve_topic_name(CMD_VEL), config.rate_hz, HELP.replace("\n", "\r\n")))
        period = 1.0 / config.rate_hz
        next_publish = time.monotonic()
        while True:
            if gamepad is not None:
                gamepad.poll()
                target = gamepad_target(gamepad.axes, config)
                for axis, value in enumerate(target):
                    state.set_target_axis(axis, value)
                for button in gamepad.buttons:
                    if button in GAMEPAD_BUTTONS:
                        call(GAMEPAD_BUTTONS[button])
                gamepad.buttons.clear()
                time.sleep(max(0.0, next_publish - time.monotonic()))
            else:
                key = read_key(fd, max(0.0, next_publish - time.monotonic()))
                if key in ("ESC", "\x03", "\x04"):
                    break
                if key is not None:
                    if state.press(key):
                        say("target vx %+.2f m/s  vy %+.2f m/s  wz %+.2f rad/s" % tuple(state.target))
                    elif key.lower() in SERVICE_KEYS:
                        call(SERVICE_KEYS[key.lower()])
                    elif key == "h":
                        say(HELP.replace("\n", "\r\n"))
            rclpy.spin_once(node, timeout_sec=0.0)
            while statuses:
                say(f"LLC: {statuses.pop(0)}")
            for item in list(pending):
                if item[1].done():
                    pending.remove(item)
                    answer = item[1].result()
                    say(f"{item[0]}: {'ok' if answer.success else 'refused'}: {answer.message}")
            now = time.monotonic()
            if now >= next_publish:
                publish(state.advance(period))
                next_publish = max(next_publish + period, now)
    except KeyboardInterrupt:
        pass
    finally:
        if saved is not None:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        publish((0.0, 0.0, 0.0))
        # Reliable: wait until the readers have it (destroying the node at once could drop it).
        acked = publisher.wait_for_all_acked(Duration(seconds=1.0))
        say("teleop: sent a zero command; bye" if acked else
            "teleop: sent a zero command, not acknowledged within 1 s (is the stack still up?); bye")
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
