"""Typed configuration dataclasses loaded from ROS 2 parameter YAML files.

Each node owns one frozen-or-plain dataclass with defaults (``default_config()``
style); this module only knows how to fill such a dataclass from a mapping or a
``ros__parameters`` YAML file, and to turn it back into flat ROS parameters.

Nested dataclasses are supported (``mpc.horizon`` in YAML is a nested mapping,
and a flat ROS parameter ``mpc.horizon``).  Unknown keys are an error, so a typo
in a YAML file fails loudly instead of being silently ignored.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value or file is invalid."""


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if dataclasses.is_dataclass(annotation):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a mapping for {annotation.__name__}, got {value!r}")
        return config_from_dict(annotation, value, prefix=f"{key}.")
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true/false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis and len(args) != len(value):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        item_type = args[0] if args else Any
        items = [
            _coerce(v, args[i] if origin is tuple and args and args[-1] is not Ellipsis else item_type, f"{key}[{i}]")
            for i, v in enumerate(value)
        ]
        return tuple(items) if origin is tuple else items
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{key}: expected one of {args}, got {value!r}")
        return value
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        if value is None and type(None) in args:
            return None
        for candidate in args:
            if candidate is type(None):
                continue
            try:
                return _coerce(value, candidate, key)
            except ConfigError:
                continue
        raise ConfigError(f"{key}: {value!r} matches none of {args}")
    return value


def config_from_dict(cls: type[T], values: Mapping[str, Any], prefix: str = "") -> T:
    """Build dataclass ``cls`` from ``values``; missing keys keep their defaults.

    Raises:
        ConfigError: on an unknown key or a value of the wrong type.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = set(values) - set(fields)
    if unknown:
        raise ConfigError(
            f"unknown parameter(s) {', '.join(prefix + u for u in sorted(unknown))} for "
            f"{cls.__name__}; known: {', '.join(sorted(fields))}"
        )
    kwargs = {name: _coerce(v, hints[name], prefix + name) for name, v in values.items()}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{cls.__name__}: {exc}") from exc


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """``{"a.b": 1}`` -> ``{"a": {"b": 1}}`` (ROS parameter names use dots)."""
    nested: dict[str, Any] = {}
    for key, value in flat.items():
        node = nested
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return nested


def flatten(cfg: Any, prefix: str = "") -> dict[str, Any]:
    """Dataclass -> flat ``{"a.b": value}`` dict (tuples become lists), for ROS parameters."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            out.update(flatten(value, prefix=f"{prefix}{f.name}."))
        elif isinstance(value, tuple):
            out[prefix + f.name] = list(value)
        else:
            out[prefix + f.name] = value
    return out


def node_key_matches(key: str, node_fqn: str) -> bool:
    """Whether ROS applies a parameter file's node key ``key`` to the node whose fully
    qualified name is ``node_fqn`` (rcl's rules: a key without a leading ``/`` is
    absolute, ``/*`` stands for one name token, ``/**`` for any number of them)."""
    import re  # noqa: PLC0415

    pattern = ""
    for token in key.strip("/").split("/"):
        pattern += {"**": "(/[^/]+)*", "*": "/[^/]+"}.get(token, "/" + re.escape(token))
    return re.fullmatch(pattern, "/" + node_fqn.strip("/")) is not None


def load_ros_parameters(path: str | Path, node_name: str | None = None,
                        namespace: str = "/") -> dict[str, Any]:
    """The ``ros__parameters`` that ROS gives node ``node_name`` in ``namespace`` from a
    YAML file: those of every node key that matches it (``node_key_matches``), later
    keys winning, as rcl applies them; with ``node_name`` None, those of the only node."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read parameter file {path}: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: top level must be a mapping of node names")
    if node_name is None:
        if len(data) != 1:
            raise ConfigError(f"{path}: holds {len(data)} nodes; say which one")
        keys = [next(iter(data))]
        fqn = str(keys[0])
    else:
        fqn = f"{namespace.rstrip('/')}/{node_name}"
        keys = [key for key in data if node_key_matches(str(key), fqn)]
    if not keys:
        raise ConfigError(f"{path}: no entry for node {fqn} (node keys: "
                          f"{', '.join(map(str, data)) or 'none'}; '/**/{node_name}' matches it "
                          "in any namespace)")
    merged: dict[str, Any] = {}
    for key in keys:
        entry = data[key]
        params = entry.get("ros__parameters") if isinstance(entry, Mapping) else None
        if not isinstance(params, Mapping):
            raise ConfigError(f"{path}: {key}.ros__parameters missing or not a mapping")
        merged.update(params)
    return merged


def load_config(cls: type[T], path: str | Path, node_name: str | None = None) -> T:
    """Load dataclass ``cls`` from the ``ros__parameters`` of node ``/node_name`` in a YAML file."""
    params = load_ros_parameters(path, node_name)
    # Accept both nested mappings and flat dotted keys.
    return config_from_dict(cls, unflatten(params) if any("." in k for k in params) else params)
