"""Interface (message type) lookup the ament way, without rclpy.

* ``ament_prefixes()`` / ``package_prefix()``: the ``AMENT_PREFIX_PATH`` entries and the
  prefix that holds a package (``share/ament_index/resource_index/packages/<pkg>``).
* ``interface_file(type)``: ``<prefix>/share/<pkg>/msg/<Name>.msg`` (also srv/action).
* ``full_message_definition(type)``: the complete ``ros2msg`` definition text rosbag2
  stores in bags (mcap schema, sqlite3 ``message_definitions``): the type's .msg text,
  then every nested type, depth-first, each after the two-line delimiter
  ``"=" * 80`` / ``MSG: pkg/Name`` -- the algorithm of rosbag2's
  ``LocalMessageDefinitionSource``, comments included.
* ``type_hash(type)``: the ``RIHS01_...`` hash rosidl generated next to the .msg
  (``<Name>.json``), which DDS also advertises; falls back to rosbags' computation.
* ``message_class(type)``: the rclpy message class (``importlib``), or an error that
  says why not.
* ``typestore_for(types)``: a rosbags typestore that can (de)serialize these types,
  built from the installed .msg files (so custom go2_msgs types work).

Type names are accepted as ``pkg/msg/Name`` or ``pkg/Name``; ``normalize_type`` gives
the ``pkg/msg/Name`` form.
"""

from __future__ import annotations

import importlib
import json
import os
import re
from functools import lru_cache
from pathlib import Path

DELIMITER = "=" * 80

PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})

# A field type at the start of a .msg line ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"),
# the regex rosbag2 uses.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_BOUNDED = re.compile(r"^(string|wstring)<=\d+$")


class InterfaceError(LookupError):
    """A type or package could not be found; the message says where it looked."""


# ----------------------------------------------------------------------------- names


def normalize_type(type_name: str, default_kind: str = "msg") -> str:
    """``pkg/Name`` or ``pkg/msg/Name`` -> ``pkg/msg/Name``; raises on other forms."""
    parts = type_name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/{default_kind}/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return "/".join(parts)
    raise InterfaceError(
        f"'{type_name}' is not a valid type name: expected 'package/msg/Name' "
        f"(e.g. go2_msgs/msg/LowState) or 'package/Name'")


def split_type(type_name: str) -> tuple[str, str, str]:
    package, kind, name = normalize_type(type_name).split("/")
    return package, kind, name


# ----------------------------------------------------------------------------- ament index


def ament_prefixes() -> list[Path]:
    """``AMENT_PREFIX_PATH`` entries, in order, that exist."""
    entries = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    seen, result = set(), []
    for entry in entries:
        if not entry or entry in seen:
            continue
        seen.add(entry)
        if Path(entry).is_dir():
            result.append(Path(entry))
    return result


def _resource_dir(prefix: Path, resource_type: str) -> Path:
    return prefix / "share" / "ament_index" / "resource_index" / resource_type


def packages() -> dict[str, Path]:
    """Every package of the ament index: name -> prefix (the first prefix wins)."""
    result: dict[str, Path] = {}
    for prefix in ament_prefixes():
        directory = _resource_dir(prefix, "packages")
        if directory.is_dir():
            for marker in directory.iterdir():
                result.setdefault(marker.name, prefix)
    return dict(sorted(result.items()))


def package_prefix(package: str) -> Path:
    """The install prefix of ``package``; InterfaceError when it is not in the index."""
    for prefix in ament_prefixes():
        if (_resource_dir(prefix, "packages") / package).exists():
            return prefix
    raise InterfaceError(f"Package '{package}' not found "
                         f"(searched AMENT_PREFIX_PATH: {_prefix_summary()})")


def _prefix_summary() -> str:
    prefixes = ament_prefixes()
    return os.pathsep.join(map(str, prefixes)) if prefixes else "<empty>"


def package_interfaces(package: str) -> list[str]:
    """Interfaces of a package (``pkg/msg/Name``, ``pkg/srv/Name`` ...), from the index."""
    prefix = package_prefix(package)
    marker = _resource_dir(prefix, "rosidl_interfaces") / package
    names: list[str] = []
    if marker.exists():
        for line in marker.read_text().splitlines():
            line = line.strip()
            # Lines look like "msg/LowState.idl" and "msg/LowState.msg".
            if line.endswith(".idl") and "/" in line:
                kind, file_name = line.split("/", 1)
                names.append(f"{package}/{kind}/{file_name[:-4]}")
    else:  # no index entry: look at the files
        share = prefix / "share" / package
        for kind in ("msg", "srv", "action"):
            names += [f"{package}/{kind}/{p.stem}" for p in sorted((share / kind).glob(f"*.{kind}"))]
    return sorted(set(names))


def all_interfaces() -> dict[str, list[str]]:
    """package -> its interfaces, for every package that has rosidl interfaces."""
    result: dict[str, list[str]] = {}
    for prefix in ament_prefixes():
        directory = _resource_dir(prefix, "rosidl_interfaces")
        if directory.is_dir():
            for marker in sorted(directory.iterdir()):
                if marker.name not in result:
                    result[marker.name] = package_interfaces(marker.name)
    return dict(sorted(result.items()))


# ----------------------------------------------------------------------------- files


def interface_file(type_name: str) -> Path:
    """``<prefix>/share/<pkg>/<kind>/<Name>.<kind>``; InterfaceError naming what exists."""
    package, kind, name = split_type(type_name)
    prefix = package_prefix(package)
    path = prefix / "share" / package / kind / f"{name}.{kind}"
    if path.is_file():
        return path
    existing = [n.split("/")[-1] for n in package_interfaces(package) if n.split("/")[1] == kind]
    hint = f"; {package} has: {', '.join(existing)}" if existing else ""
    raise InterfaceError(f"Could not find the interface '{package}/{kind}/{name}' "
                         f"(no file {path}){hint}")


@lru_cache(maxsize=None)
def _read_definition(type_name: str) -> str:
    return interface_file(type_name).read_text()


def _strip_comment(line: str) -> str:
    return line.split("#", 1)[0].strip()


def message_dependencies(text: str, package: str) -> list[str]:
    """Nested message types named in .msg ``text`` (``pkg/Name`` form), sorted, unique.

    Same rule as rosbag2: the first word of each line that is not a primitive type;
    a name without a package belongs to ``package``.
    """
    deps = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        type_token = match.group(1)
        if type_token in PRIMITIVE_TYPES or _BOUNDED.match(type_token):
            continue
        deps.add(type_token if "/" in type_token else f"{package}/{type_token}")
    return sorted(deps)


def _short(type_name: str) -> str:
    package, _, name = split_type(type_name)
    return f"{package}/{name}"


def full_message_definition(type_name: str) -> str:
    """The complete ros2msg definition of a message type (see the module docstring)."""
    seen: set[str] = set()

    def append(current: str, depth: int) -> str:
        if depth <= 0:
            raise InterfaceError(f"recursion too deep resolving the definition of {type_name}")
        text = _read_definition(normalize_type(current))
        package = split_type(current)[0]
        result = text
        for dep in message_dependencies(text, package):
            short = _short(dep)
            if short in seen:
                continue
            seen.add(short)
            result += f"\n{DELIMITER}\nMSG: {short}\n" + append(dep, depth - 1)
        return result

    return append(type_name, 50)


def type_hash(type_name: str) -> str:
    """RIHS01 type hash of a message type ('' when it cannot be determined)."""
    full = normalize_type(type_name)
    try:
        path = interface_file(full).with_suffix(".json")
        for entry in json.loads(path.read_text()).get("type_hashes", []):
            if entry.get("type_name") == full:
                return entry["hash_string"]
    except (InterfaceError, OSError, ValueError, KeyError):
        pass
    try:
        return typestore_for([full]).hash_rihs01(full)
    except Exception:  # noqa: BLE001 - hash is optional metadata
        return ""


# ----------------------------------------------------------------------------- classes


def message_class(type_name: str):
    """The rclpy (rosidl-generated) Python class of a message type."""
    package, kind, name = split_type(type_name)
    try:
        module = importlib.import_module(f"{package}.{kind}")
    except ImportError as exc:
        raise InterfaceError(
            f"The message type '{package}/{kind}/{name}' is not available in this "
            f"environment: cannot import {package}.{kind} ({exc}). Is the package built "
            f"and the workspace sourced?") from None
    try:
        cls = getattr(module, name)
    except AttributeError:
        available = sorted(n for n in dir(module) if not n.startswith("_") and n[0].isupper())
        raise InterfaceError(f"The message type '{package}/{kind}/{name}' does not exist; "
                             f"{package}.{kind} has: {', '.join(available)}") from None
    return cls


def class_type_name(cls_or_msg) -> str:
    """``pkg/msg/Name`` of an rclpy message class or instance."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    module = cls.__module__.split(".")
    return f"{module[0]}/{module[1]}/{cls.__name__}"


# ----------------------------------------------------------------------------- rosbags


def typestore_for(type_names, extra_definitions: dict[str, str] | None = None):
    """A rosbags typestore that knows ``type_names`` (and their nested types).

    Definitions come from ``extra_definitions`` (type -> full ros2msg text, e.g. from a
    bag) first, then from the installed .msg files, then from rosbags' bundled Jazzy
    types.  Types that are found nowhere are left out (deserializing them raises).
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}

    def add(text: str, name: str) -> None:
        try:
            parsed = get_types_from_msg(text, name)
        except Exception:  # noqa: BLE001 - an unparsable definition is skipped
            return
        for key, value in parsed.items():
            types.setdefault(key, value)

    for name, text in (extra_definitions or {}).items():
        if text:
            add(text, normalize_type(name))
    for name in type_names:
        full = normalize_type(name)
        if full in types:
            continue
        try:
            add(full_message_definition(full), full)
        except InterfaceError:
            pass
    try:
        store.register(types)
    except Exception:  # noqa: BLE001 - conflicting definition: prefer the given ones
        from rosbags.typesys import get_typestore as _get

        store = _get(Stores.EMPTY)
        store.register(types)
    return store
