"""Message <-> text conversions with ros2cli's conventions (no rosidl_runtime_py wheel).

* ``message_to_dict`` / ``message_to_yaml`` / ``message_to_csv``: what
  ``ros2 topic echo`` prints (rosidl_runtime_py's ``message_to_ordereddict``,
  ``message_to_yaml`` and ``message_to_csv``: field order kept, numpy arrays as lists,
  strings and arrays longer than ``truncate_length`` cut with ``'...'``, ``no_arr`` /
  ``no_str`` abbreviations).
* ``value_to_text``: one selected field (``--field a.b``).
* ``set_message_fields``: fill a message from a YAML dict (``ros2 topic pub``), with
  ros2cli's ``'now'`` (builtin_interfaces/Time) and ``'auto'`` (std_msgs/Header) values.
* ``get_field``: follow a dotted field path (``motor_state.3.q``; a number indexes an
  array, an extension of ros2cli's ``--field``).

Works on rclpy message objects (anything with ``get_fields_and_field_types``) and,
for the read-only functions, on rosbags message dataclasses too.
"""

from __future__ import annotations

import array
import re
import sys
from typing import Any, Callable

import numpy as np
import yaml

_ARRAY_TYPE = re.compile(r"^(?P<base>.+?)\[(?P<bound><=)?(?P<size>\d*)\]$")
_SEQUENCE_TYPE = re.compile(r"^sequence<(?P<base>[^,>]+)(?:,\s*(?P<size>\d+))?>$")
_FLOAT_TYPES = {"float", "double", "float32", "float64", "long double"}
_INT_TYPES = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
              "char", "byte", "octet"}
_SEQUENCE_VALUES = (list, tuple, array.array, np.ndarray)


class FieldError(ValueError):
    """A field name, path or value does not fit the message."""


# ----------------------------------------------------------------------------- introspection


def is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types") or hasattr(value, "__msgtype__")


def message_fields(msg: Any) -> dict[str, str]:
    """field name -> type string, in definition order (rclpy or rosbags message)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return dict(msg.get_fields_and_field_types())
    # rosbags dataclass: no type strings; names from the dataclass fields.
    import dataclasses

    return {f.name: "" for f in dataclasses.fields(msg) if not f.name.startswith("__")}


def parse_array_type(type_str: str) -> tuple[str, int | None, bool] | None:
    """``'float[4]'`` -> ('float', 4, True); ``'sequence<double>'`` -> ('double', None, False).

    Returns None for a non-array type.  The last item says fixed size.
    """
    match = _SEQUENCE_TYPE.match(type_str)
    if match:
        size = match.group("size")
        return match.group("base"), int(size) if size else None, False
    match = _ARRAY_TYPE.match(type_str)
    if match:
        size = match.group("size")
        fixed = match.group("bound") is None and bool(size)
        return match.group("base"), int(size) if size else None, fixed
    return None


def _abbreviate(value, type_str: str) -> str:
    parsed = parse_array_type(type_str) if type_str else None
    if parsed and parsed[2]:
        return f"<array type: {parsed[0]}[{len(value)}]>"
    base = parsed[0] if parsed else type(value[0]).__name__ if len(value) else "unknown"
    return f"<sequence type: {base}, length: {len(value)}>"


# ----------------------------------------------------------------------------- to text


def _convert(value: Any, type_str: str, truncate_length: int | None, no_arr: bool,
             no_str: bool) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bytes):
        text = "".join(chr(c) for c in value)
        if truncate_length is not None and len(text) > truncate_length:
            text = text[:truncate_length] + "..."
        return text
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if isinstance(value, _SEQUENCE_VALUES):
        if no_arr:
            return _abbreviate(value, type_str)
        parsed = parse_array_type(type_str) if type_str else None
        element_type = parsed[0] if parsed else ""
        items = list(value)
        cut = truncate_length is not None and len(items) > truncate_length
        if cut:
            items = items[:truncate_length]
        out = [_convert(v, element_type, truncate_length, no_arr, no_str) for v in items]
        return out + ["..."] if cut else out
    if isinstance(value, (bool, int, float)) or value is None:
        return value
    if is_message(value):
        return message_to_dict(value, truncate_length=truncate_length, no_arr=no_arr,
                               no_str=no_str)
    return str(value)


def message_to_dict(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False) -> dict:
    """Nested dict of plain Python values, fields in definition order."""
    return {name: _convert(getattr(msg, name), type_str, truncate_length, no_arr, no_str)
            for name, type_str in message_fields(msg).items()}


class _Dumper(yaml.SafeDumper):
    """SafeDumper that never aliases repeated objects."""

    def ignore_aliases(self, data):  # noqa: D102
        return True


def dump_yaml(data: Any, flow_style: bool = False) -> str:
    return yaml.dump(data, Dumper=_Dumper, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style, sort_keys=False)


def message_to_yaml(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                    no_str: bool = False, flow_style: bool = False) -> str:
    """YAML text as ``ros2 topic echo`` prints it (ends with a newline)."""
    return dump_yaml(message_to_dict(msg, truncate_length=truncate_length, no_arr=no_arr,
                                     no_str=no_str), flow_style)


def _csv_value(value: Any, type_str: str, truncate_length: int | None, no_arr: bool,
               no_str: bool) -> str:
    if isinstance(value, _SEQUENCE_VALUES):
        if no_arr:
            return _abbreviate(value, type_str)
        parsed = parse_array_type(type_str) if type_str else None
        element_type = parsed[0] if parsed else ""
        parts = []
        for i, item in enumerate(value):
            if truncate_length is not None and i >= truncate_length:
                parts.append("...")
                break
            parts.append(_csv_value(item, element_type, truncate_length, no_arr, no_str))
        return ",".join(parts)
    if isinstance(value, (bool, bytes, float, int, str, np.number, np.bool_)):
        if isinstance(value, str) and no_str:
            return f"<string length: <{len(value)}>>"
        if isinstance(value, (bytes, str)) and truncate_length is not None \
                and len(value) > truncate_length:
            value = value[:truncate_length] + (b"..." if isinstance(value, bytes) else "...")
        return str(value)
    if is_message(value):
        return message_to_csv(value, truncate_length=truncate_length, no_arr=no_arr,
                              no_str=no_str)
    return str(value)


def message_to_csv(msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
                   no_str: bool = False) -> str:
    """One line of comma-separated values, nested fields flattened (``--csv``)."""
    if not is_message(msg):
        return _csv_value(msg, "", truncate_length, no_arr, no_str)
    return ",".join(_csv_value(getattr(msg, name), type_str, truncate_length, no_arr, no_str)
                    for name, type_str in message_fields(msg).items())


def value_to_text(value: Any, *, type_str: str = "", truncate_length: int | None = None,
                  no_arr: bool = False, no_str: bool = False, flow_style: bool = False) -> str:
    """Text of a selected field: a message or array as YAML, a scalar as its value."""
    if is_message(value):
        return message_to_yaml(value, truncate_length=truncate_length, no_arr=no_arr,
                               no_str=no_str, flow_style=flow_style)
    converted = _convert(value, type_str, truncate_length, no_arr, no_str)
    if isinstance(converted, list):
        return dump_yaml(converted, flow_style)
    if isinstance(converted, bool):
        return ("true" if converted else "false") + "\n"
    return f"{converted}\n"


def get_field(msg: Any, path: str) -> tuple[Any, str]:
    """Follow ``a.b.c`` (numbers index arrays); returns (value, type string or '')."""
    value, type_str = msg, ""
    for part in [p for p in path.strip().split(".") if p]:
        if isinstance(value, _SEQUENCE_VALUES) and part.lstrip("-").isdigit():
            try:
                value = value[int(part)]
            except IndexError:
                raise FieldError(f"index {part} is out of range (length {len(value)})") from None
            parsed = parse_array_type(type_str) if type_str else None
            type_str = parsed[0] if parsed else ""
            continue
        if not is_message(value):
            raise FieldError(f"cannot select '{part}' of a value of type {type(value).__name__}")
        fields = message_fields(value)
        if part not in fields:
            raise FieldError(f"'{part}' is not a field of {_type_label(value)}; fields: "
                             f"{', '.join(fields)}")
        value, type_str = getattr(value, part), fields[part]
    return value, type_str


def _type_label(msg: Any) -> str:
    cls = type(msg)
    if hasattr(msg, "__msgtype__"):
        return msg.__msgtype__
    module = cls.__module__.split(".")
    return f"{module[0]}/msg/{cls.__name__}" if len(module) >= 2 else cls.__name__


# ----------------------------------------------------------------------------- from YAML


def parse_yaml_values(text: str) -> dict:
    """Parse the YAML argument of ``ros2 topic pub``; '' means all defaults."""
    try:
        values = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        raise FieldError(f"the message values are not valid YAML: {exc}") from None
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise FieldError("the message values must be a YAML dictionary, e.g. "
                         "\"{data: hello}\" or \"{linear: {x: 0.5}}\"")
    return values


def _message_class_for(type_str: str):
    from .interfaces import message_class

    return message_class(type_str)


def _scalar(type_str: str, value: Any, field: str) -> Any:
    try:
        if type_str in _FLOAT_TYPES:
            if isinstance(value, bool):
                raise TypeError
            return float(value)
        if type_str in ("boolean", "bool"):
            if isinstance(value, str):
                low = value.strip().lower()
                if low in ("true", "1", "yes", "on"):
                    return True
                if low in ("false", "0", "no", "off"):
                    return False
                raise TypeError
            return bool(value)
        if type_str in ("octet", "byte"):
            return bytes([int(value)]) if not isinstance(value, bytes) else value
        if type_str in _INT_TYPES:
            if isinstance(value, float) and not value.is_integer():
                raise TypeError
            return int(value)
        if type_str.startswith(("string", "wstring")):
            return value if isinstance(value, str) else str(value)
    except (TypeError, ValueError):
        raise FieldError(f"field '{field}' is {type_str}: cannot use {value!r}") from None
    raise FieldError(f"field '{field}' has a type this tool cannot fill: {type_str}")


def _now_time(now: Callable[[], Any] | None):
    if now is None:
        from builtin_interfaces.msg import Time

        import time as _time

        ns = _time.time_ns()
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    return now()


def _value_for(type_str: str, current: Any, value: Any, field: str,
               now: Callable[[], Any] | None) -> Any:
    parsed = parse_array_type(type_str)
    if parsed is not None:
        base, size, fixed = parsed
        if not isinstance(value, (list, tuple)):
            raise FieldError(f"field '{field}' is {type_str}: expected a list, got {value!r}")
        if size is not None and len(value) > size:
            raise FieldError(f"field '{field}' is {type_str}: at most {size} values, "
                             f"got {len(value)}")
        if "/" in base:  # array of messages
            if fixed:
                items = list(current)
                for i, item_value in enumerate(value):
                    items[i] = _value_for(base, items[i], item_value, f"{field}[{i}]", now)
                return items
            cls = _message_class_for(base)
            return [_value_for(base, cls(), v, f"{field}[{i}]", now) for i, v in enumerate(value)]
        if fixed and len(value) != size:
            raise FieldError(f"field '{field}' is {type_str}: expected {size} values, "
                             f"got {len(value)}")
        return [_scalar(base, v, f"{field}[{i}]") for i, v in enumerate(value)]
    if "/" in type_str:  # nested message
        if type_str in ("builtin_interfaces/Time", "builtin_interfaces/msg/Time") and value == "now":
            return _now_time(now)
        if type_str in ("std_msgs/Header", "std_msgs/msg/Header") and value == "auto":
            current.stamp = _now_time(now)
            return current
        if not isinstance(value, dict):
            raise FieldError(f"field '{field}' is a {type_str} message: expected a dictionary, "
                             f"got {value!r}")
        set_message_fields(current, value, now=now, _prefix=f"{field}.")
        return current
    return _scalar(type_str, value, field)


def set_message_fields(msg: Any, values: dict, *, now: Callable[[], Any] | None = None,
                       _prefix: str = "") -> Any:
    """Set the fields of an rclpy message from a dict (nested dicts for messages)."""
    fields = message_fields(msg)
    for name, value in values.items():
        if name not in fields:
            raise FieldError(f"'{_prefix}{name}' is not a field of {_type_label(msg)}; fields: "
                             f"{', '.join(fields)}")
        new_value = _value_for(fields[name], getattr(msg, name), value, _prefix + name, now)
        try:
            setattr(msg, name, new_value)
        except (AssertionError, TypeError, ValueError) as exc:
            raise FieldError(f"field '{_prefix}{name}' ({fields[name]}): cannot set "
                             f"{value!r}: {exc}") from None
    return msg
