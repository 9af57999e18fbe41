"""ros2cli-style message text (go2_tools.msg_format): YAML, CSV, fields, filling from YAML."""

from __future__ import annotations

import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the built workspace (run via scripts/test.py)")

from geometry_msgs.msg import Twist  # noqa: E402
from go2_msgs.msg import LowCmd, LowState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from go2_tools.msg_format import (FieldError, get_field, message_to_csv,  # noqa: E402
                                  message_to_yaml, parse_yaml_values, set_message_fields,
                                  value_to_text)


def _lowstate() -> LowState:
    msg = LowState()
    msg.tick = 7
    msg.header.frame_id = "base"
    msg.motor_state[2].q = 0.5
    msg.foot_force = [1.0, 2.0, 3.0, 4.0]
    return msg


def test_yaml_like_ros2_topic_echo():
    assert message_to_yaml(String(data="hi")) == "data: hi\n"
    text = message_to_yaml(_lowstate())
    assert text.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: base\n"
                           "tick: 7\nmotor_state:\n- mode: 0\n  q: 0.0\n")
    assert "foot_force:\n- 1.0\n- 2.0\n- 3.0\n- 4.0\n" in text
    assert "- 1.0\n- 2.0" not in message_to_yaml(_lowstate(), no_arr=True)
    assert "foot_force: '<array type: float[4]>'" in message_to_yaml(_lowstate(), no_arr=True)
    assert message_to_yaml(String(data="abcdef"), truncate_length=3) == "data: abc...\n"
    assert message_to_yaml(String(data=""), ) == "data: ''\n"


def test_csv_and_fields():
    twist = Twist()
    twist.linear.x = 0.5
    twist.angular.z = -1.0
    assert message_to_csv(twist) == "0.5,0.0,0.0,0.0,0.0,-1.0"
    value, type_str = get_field(_lowstate(), "motor_state.2.q")
    assert value == 0.5 and type_str == "float"
    assert value_to_text(get_field(_lowstate(), "tick")[0]) == "7\n"
    assert value_to_text(*get_field(_lowstate(), "foot_force")[:1]) == "- 1.0\n- 2.0\n- 3.0\n- 4.0\n"
    with pytest.raises(FieldError, match="not a field"):
        get_field(_lowstate(), "header.nope")


def test_set_message_fields_from_yaml():
    msg = set_message_fields(LowCmd(), parse_yaml_values(
        "{tick: 3, motor_cmd: [{q: 0.25, kp: 28}, {mode: 1}]}"))
    assert msg.tick == 3 and msg.motor_cmd[0].kp == 28.0 and msg.motor_cmd[1].mode == 1
    assert msg.motor_cmd[0].q == 0.25 and msg.motor_cmd[2].q == 0.0
    stamped = set_message_fields(LowCmd(), {"header": "auto"})
    assert stamped.header.stamp.sec > 0
    with pytest.raises(FieldError, match="cannot use"):
        set_message_fields(Twist(), {"linear": {"x": "fast"}})
    with pytest.raises(FieldError, match="expected 4 values"):
        set_message_fields(LowState(), {"foot_force": [1.0]})
    with pytest.raises(FieldError, match="YAML dictionary"):
        parse_yaml_values("[1, 2]")
