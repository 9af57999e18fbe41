"""Type lookup and message definitions (go2_tools.interfaces), against the installed .msg files."""

from __future__ import annotations

import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the built workspace (run via scripts/test.py)")

from go2_tools import interfaces  # noqa: E402


def test_normalize_type():
    assert interfaces.normalize_type("go2_msgs/LowState") == "go2_msgs/msg/LowState"
    assert interfaces.normalize_type("go2_msgs/msg/LowState") == "go2_msgs/msg/LowState"
    with pytest.raises(interfaces.InterfaceError, match="not a valid type name"):
        interfaces.normalize_type("LowState")


def test_interface_file_and_missing_type_lists_existing():
    path = interfaces.interface_file("go2_msgs/msg/LowState")
    assert path.name == "LowState.msg" and path.parent.name == "msg"
    with pytest.raises(interfaces.InterfaceError, match="LowState") as info:
        interfaces.interface_file("go2_msgs/msg/NoSuchType")
    assert "MpcOutput" in str(info.value)
    with pytest.raises(interfaces.InterfaceError, match="Package 'no_such_pkg' not found"):
        interfaces.interface_file("no_such_pkg/msg/X")


def test_full_definition_is_rosbag2_concatenation():
    text = interfaces.full_message_definition("go2_msgs/msg/LowState")
    own = interfaces.interface_file("go2_msgs/msg/LowState").read_text()
    assert text.startswith(own)  # the type's own file first, comments included
    sections = [s.split("\n", 1)[0] for s in text.split("=" * 80 + "\nMSG: ")[1:]]
    assert sorted(sections) == sorted({"std_msgs/Header", "builtin_interfaces/Time",
                                       "go2_msgs/MotorState", "go2_msgs/IMUState"})
    # rosbags parses it (what readers without the package do)
    from rosbags.typesys import get_types_from_msg

    types = get_types_from_msg(text, "go2_msgs/msg/LowState")
    assert {"go2_msgs/msg/LowState", "go2_msgs/msg/MotorState"} <= set(types)


def test_type_hash_matches_rosidl_and_rosbags():
    rihs = interfaces.type_hash("go2_msgs/msg/MpcOutput")
    assert rihs.startswith("RIHS01_")
    store = interfaces.typestore_for(["go2_msgs/msg/MpcOutput"])
    assert store.hash_rihs01("go2_msgs/msg/MpcOutput") == rihs


def test_message_class_errors_are_explicit():
    from go2_msgs.msg import LowState

    assert interfaces.message_class("go2_msgs/LowState") is LowState
    assert interfaces.class_type_name(LowState()) == "go2_msgs/msg/LowState"
    with pytest.raises(interfaces.InterfaceError, match="does not exist"):
        interfaces.message_class("go2_msgs/msg/Nope")
    with pytest.raises(interfaces.InterfaceError, match="not available"):
        interfaces.message_class("nonexistent_pkg_xyz/msg/Nope")
