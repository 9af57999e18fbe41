"""Independent references for the Go2's unitree_sdk2 interface, shared by the tests.

- ``CLowCmd`` / ``CLowState``: the C structs of unitree_sdk2's IDL written out by hand for
  ``ctypes``, which lays them out by the platform's C rules (unitree_sdk2 states 812 and
  1180 bytes);
- ``reference_crc``: ``crcmod``'s CRC-32/MPEG-2 over such a struct, as unitree_sdk2's
  ``crc32_core`` takes it;
- ``cyclone_types``: CycloneDDS (the robot's DDS, through the ``cyclonedds`` package)
  types of LowCmd_ / LowState_ with unitree_sdk2's type names, to play the robot's side.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import importlib
import types

import numpy as np

u8, i8, u16, i16, u32, i32, f32 = (ctypes.c_uint8, ctypes.c_int8, ctypes.c_uint16, ctypes.c_int16,
                                   ctypes.c_uint32, ctypes.c_int32, ctypes.c_float)


class CMotorCmd(ctypes.Structure):
    _fields_ = [("mode", u8), ("q", f32), ("dq", f32), ("tau", f32), ("kp", f32), ("kd", f32),
                ("reserve", u32 * 3)]


class CBmsCmd(ctypes.Structure):
    _fields_ = [("off", u8), ("reserve", u8 * 3)]


class CLowCmd(ctypes.Structure):
    _fields_ = [("head", u8 * 2), ("level_flag", u8), ("frame_reserve", u8), ("sn", u32 * 2),
                ("version", u32 * 2), ("bandwidth", u16), ("motor_cmd", CMotorCmd * 20),
                ("bms_cmd", CBmsCmd), ("wireless_remote", u8 * 40), ("led", u8 * 12), ("fan", u8 * 2),
                ("gpio", u8), ("reserve", u32), ("crc", u32)]


class CIMUState(ctypes.Structure):
    _fields_ = [("quaternion", f32 * 4), ("gyroscope", f32 * 3), ("accelerometer", f32 * 3),
                ("rpy", f32 * 3), ("temperature", i8)]


class CMotorState(ctypes.Structure):
    _fields_ = [("mode", u8), ("q", f32), ("dq", f32), ("ddq", f32), ("tau_est", f32), ("q_raw", f32),
                ("dq_raw", f32), ("ddq_raw", f32), ("temperature", i8), ("lost", u32), ("reserve", u32 * 2)]


class CBmsState(ctypes.Structure):
    _fields_ = [("version_high", u8), ("version_low", u8), ("status", u8), ("soc", u8), ("current", i32),
                ("cycle", u16), ("bq_ntc", i8 * 2), ("mcu_ntc", i8 * 2), ("cell_vol", u16 * 15)]


class CLowState(ctypes.Structure):
    _fields_ = [("head", u8 * 2), ("level_flag", u8), ("frame_reserve", u8), ("sn", u32 * 2),
                ("version", u32 * 2), ("bandwidth", u16), ("imu_state", CIMUState),
                ("motor_state", CMotorState * 20), ("bms_state", CBmsState), ("foot_force", i16 * 4),
                ("foot_force_est", i16 * 4), ("tick", u32), ("wireless_remote", u8 * 40), ("bit_flag", u8),
                ("adc_reel", f32), ("temperature_ntc1", i8), ("temperature_ntc2", i8), ("power_v", f32),
                ("power_a", f32), ("fan_frequency", u16 * 4), ("reserve", u32), ("crc", u32)]


_RANGES = {u8: (0, 256), i8: (-128, 128), u16: (0, 1 << 16), i16: (-(1 << 15), 1 << 15),
           u32: (0, 1 << 32), i32: (-(1 << 31), 1 << 31)}


def _members(c_struct):
    for name, ctype in c_struct._fields_:
        length = getattr(ctype, "_length_", None)
        element = ctype._type_ if length is not None else ctype
        yield name, element, length


def _is_struct(element) -> bool:
    return isinstance(element, type) and issubclass(element, ctypes.Structure)


def fill_random(ros_msg, c_struct, rng: np.random.Generator) -> None:
    """Give a ROS message and a ctypes struct the same random values."""
    for name, element, length in _members(c_struct):
        if _is_struct(element):
            if length is None:
                fill_random(getattr(ros_msg, name), getattr(c_struct, name), rng)
            else:
                for ros_item, c_item in zip(getattr(ros_msg, name), getattr(c_struct, name)):
                    fill_random(ros_item, c_item, rng)
            continue
        count = length or 1
        if element is f32:
            values = [float(v) for v in np.float32(rng.normal(scale=10.0, size=count))]
        else:
            values = [int(v) for v in rng.integers(*_RANGES[element], size=count, dtype=np.int64)]
        if length is None:
            setattr(ros_msg, name, values[0])
            setattr(c_struct, name, values[0])
        else:
            setattr(ros_msg, name, values)
            getattr(c_struct, name)[:] = values


def c_struct_of(ros_msg, c_type):
    """The ctypes struct ``c_type`` holding the values of ``ros_msg``."""
    out = c_type()
    for name, element, length in _members(c_type):
        value = getattr(ros_msg, name)
        if _is_struct(element):
            if length is None:
                setattr(out, name, c_struct_of(value, element))
            else:
                for i, item in enumerate(value):
                    getattr(out, name)[i] = c_struct_of(item, element)
        elif length is None:
            setattr(out, name, value)
        else:
            getattr(out, name)[:] = [float(v) if element is f32 else int(v) for v in value]
    return out


def reference_crc(c_bytes: bytes) -> int:
    """crcmod's CRC-32/MPEG-2 over the struct's little-endian 32-bit words but the last,
    each most significant byte first."""
    import crcmod.predefined  # noqa: PLC0415

    words = np.frombuffer(c_bytes, "<u4")[:-1]
    return crcmod.predefined.mkCrcFun("crc-32-mpeg")(words.astype(">u4").tobytes())


# ----------------------------------------------------------------------------- CycloneDDS

#: CYCLONEDDS_URI of a participant on loopback with multicast, as Unitree's simulator sets
#: up its channels (``ChannelFactoryInitialize(1, "lo")``).
CYCLONE_ON_LOOPBACK = ('<CycloneDDS><Domain Id="any"><General><Interfaces>'
                       '<NetworkInterface name="lo" priority="default" multicast="default"/>'
                       '</Interfaces></General></Domain></CycloneDDS>')

def _ros_class(type_name: str):
    package, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def cyclone_type(ros_name: str, package: str = "unitree_go"):
    """The CycloneDDS IdlStruct of ``<package>/<ros_name>`` (type name
    ``<package>::msg::dds_::<ros_name>_``, @final, as unitree_sdk2_python declares it);
    one class per type."""
    return _cyclone_type(package, ros_name)


@functools.lru_cache(maxsize=None)
def _cyclone_type(package: str, ros_name: str):
    import cyclonedds.idl as idl  # noqa: PLC0415
    import cyclonedds.idl.annotations as annotate  # noqa: PLC0415
    import cyclonedds.idl.types as T  # noqa: PLC0415

    primitives = {"uint8": T.uint8, "int8": T.int8, "uint16": T.uint16, "int16": T.int16,
                  "uint32": T.uint32, "int32": T.int32, "int64": T.int64, "float": T.float32,
                  "boolean": bool, "string": str}
    annotations = {}
    for name, text in _ros_class(f"{package}/{ros_name}").get_fields_and_field_types().items():
        if text.startswith("sequence<"):
            annotations[name] = T.sequence[primitives[text[len("sequence<"):-1]]]
            continue
        base, _, count = text.partition("[")
        inner = cyclone_type(base.split("/")[1], base.split("/")[0]) if "/" in base else primitives[base]
        annotations[name] = T.array[inner, int(count[:-1])] if count else inner
    cls = types.new_class(f"{ros_name}_", (idl.IdlStruct,),
                          {"typename": f"{package}.msg.dds_.{ros_name}_"},
                          lambda ns: ns.update({"__annotations__": annotations}))
    return annotate.final(dataclasses.dataclass(cls))


def cyclone_from_ros(ros_msg):
    """The CycloneDDS sample with the values of a ``unitree_go`` ROS message."""
    cls = cyclone_type(type(ros_msg).__name__, type(ros_msg).__module__.split(".")[0])
    values = {}
    for name, text in type(ros_msg).get_fields_and_field_types().items():
        value = getattr(ros_msg, name)
        base, _, count = text.partition("[")
        if text.startswith("sequence<"):
            values[name] = [int(v) for v in value]
        elif "/" in base:
            values[name] = [cyclone_from_ros(v) for v in value] if count else cyclone_from_ros(value)
        elif count:
            values[name] = [v.item() if hasattr(v, "item") else v for v in value]
        else:
            values[name] = value
    return cls(**values)


def ros_from_cyclone(sample, ros_cls):
    """The ``unitree_go`` ROS message with the values of a CycloneDDS sample."""
    out = ros_cls()
    for name, text in ros_cls.get_fields_and_field_types().items():
        value = getattr(sample, name)
        base, _, count = text.partition("[")
        if text.startswith("sequence<"):
            setattr(out, name, list(value))
        elif "/" in base:
            sub = _ros_class(base)
            setattr(out, name, [ros_from_cyclone(v, sub) for v in value] if count else ros_from_cyclone(value, sub))
        else:
            setattr(out, name, list(value) if count else value)
    return out
