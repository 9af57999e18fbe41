"""Scenario specifications for bringup and experiments (``--scenario SPEC``).

Grammar: one or more items joined by ``+`` (or given as repeated ``--scenario``
options); each item is ``kind`` or ``kind:key=value,key=value``:

* ``flat``                                   flat ground (the default)
* ``uneven:h=0.04,seed=1``                   height field, height range h (m), seed
* ``slope:deg=10``                           plane tilted about the world y axis
* ``friction:mu=0.5``                        ground friction coefficient
* ``push:fx=50,fy=0,fz=0,t=5,dur=0.2,frame=body``  force on the base CoM (N) from t (s,
                                             sim time) for dur s (omit dur: continuous);
                                             frame ``world`` (default) or ``body``: the
                                             robot's heading frame (x forward, y left, z up,
                                             yaw only), turning with the robot
* ``payload:kg=5,x=0,y=0.07,z=0,t=0``        payload (kg) at a base-frame offset (m),
                                             attached at t (s)
* ``start:yaw=30``                           yaw of the robot at the start, deg
* ``motors:strength=0.95,damping=0.1``      factor on every motor's torque (1: nominal) and
                                             the joints' viscous damping, N m s/rad (default:
                                             the model's 2; the LLC still compensates 2, as
                                             a controller facing an unknown robot would)

Times are sim time from the start of the run.  At most one terrain item
(flat/uneven/slope) may be given.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Literal


class ScenarioError(ValueError):
    """A scenario specification that cannot be parsed; the message shows the bad part."""


@dataclasses.dataclass(frozen=True)
class PushEvent:
    force: tuple[float, float, float]  #: N, in ``frame``, on the base CoM
    start_s: float  #: sim time, s
    duration_s: float | None  #: s; None = continuous until the end
    #: "world", or "body": the robot's heading frame (yaw only), turning with it.
    frame: str = "world"


@dataclasses.dataclass(frozen=True)
class PayloadEvent:
    mass_kg: float
    offset_base: tuple[float, float, float]  #: m, base frame
    start_s: float = 0.0


@dataclasses.dataclass(frozen=True)
class Scenario:
    terrain: Literal["flat", "uneven", "slope"] = "flat"
    uneven_height_m: float = 0.0
    uneven_seed: int = 0
    slope_deg: float = 0.0
    friction: float | None = None  #: None = the scene default
    pushes: tuple[PushEvent, ...] = ()
    payloads: tuple[PayloadEvent, ...] = ()
    initial_yaw_deg: float = 0.0  #: yaw at the start, deg
    motor_strength: float = 1.0  #: factor on every motor's torque
    joint_damping: float | None = None  #: the joints' viscous damping, N m s/rad; None = the model's

    def describe(self) -> str:
        """A short human description, e.g. ``uneven ground (h 0.04 m, seed 1), push 50 N at 5 s``."""
        parts = {"flat": ["flat ground"],
                 "uneven": [f"uneven ground (h {self.uneven_height_m:g} m, seed {self.uneven_seed})"],
                 "slope": [f"{self.slope_deg:g} deg slope"]}[self.terrain]
        if self.friction is not None:
            parts.append(f"friction {self.friction:g}")
        for p in self.pushes:
            dur = "continuous" if p.duration_s is None else f"for {p.duration_s:g} s"
            parts.append(f"push ({', '.join(f'{f:g}' for f in p.force)}) N ({p.frame} frame) "
                         f"at {p.start_s:g} s {dur}")
        for p in self.payloads:
            parts.append(f"{p.mass_kg:g} kg payload at ({', '.join(f'{o:g}' for o in p.offset_base)}) m")
        if self.initial_yaw_deg:
            parts.append(f"start yaw {self.initial_yaw_deg:g} deg")
        if self.motor_strength != 1.0:
            parts.append(f"motor strength x{self.motor_strength:g}")
        if self.joint_damping is not None:
            parts.append(f"joint damping {self.joint_damping:g} N m s/rad")
        return ", ".join(parts)


_KEYS = {
    "flat": {},
    "uneven": {"h": float, "seed": int},
    "slope": {"deg": float},
    "friction": {"mu": float},
    "push": {"fx": float, "fy": float, "fz": float, "t": float, "dur": float, "frame": str},
    "payload": {"kg": float, "x": float, "y": float, "z": float, "t": float},
    "start": {"yaw": float},
    "motors": {"strength": float, "damping": float},
}
#: Accepted range of each key (inclusive); the stricter checks (h >= 0, mu > 0, ...)
#: follow in parse_scenario.  Forces beyond 1 kN or payloads beyond 50 kg (3x the
#: robot) are typos; seeds are numpy's range; times are sim seconds from the start.
_RANGES = {
    "uneven": {"h": (0.0, 0.3), "seed": (0, 2**32 - 1)},
    "friction": {"mu": (0.0, 5.0)},
    "push": {"fx": (-1000.0, 1000.0), "fy": (-1000.0, 1000.0), "fz": (-1000.0, 1000.0),
             "t": (0.0, math.inf), "dur": (0.0, math.inf)},
    "payload": {"kg": (0.0, 50.0), "x": (-1.0, 1.0), "y": (-1.0, 1.0), "z": (-1.0, 1.0),
                "t": (0.0, math.inf)},
    "start": {"yaw": (-180.0, 180.0)},
    "motors": {"strength": (0.5, 1.5), "damping": (0.0, 10.0)},
}
#: Accepted words of each text key.
_CHOICES = {"push": {"frame": ("world", "body")}}
_REQUIRED = {"uneven": {"h"}, "slope": {"deg"}, "friction": {"mu"}, "payload": {"kg"}, "start": {"yaw"}}


def _show(value: float | int) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def _parse_item(item: str) -> tuple[str, dict]:
    kind, _, rest = item.partition(":")
    kind = kind.strip()
    if kind not in _KEYS:
        raise ScenarioError(f"unknown scenario kind {kind!r} in {item!r}; known: {', '.join(_KEYS)}")
    values: dict = {}
    for pair in filter(None, (p.strip() for p in rest.split(","))):
        key, sep, raw = pair.partition("=")
        if not sep or key not in _KEYS[kind]:
            raise ScenarioError(f"{item!r}: expected key=value with key in "
                                f"{sorted(_KEYS[kind]) or 'nothing'}, got {pair!r}")
        try:
            values[key] = _KEYS[kind][key](raw)
        except ValueError:
            expected = {"int": "an integer", "float": "a number"}.get(_KEYS[kind][key].__name__,
                                                                    _KEYS[kind][key].__name__)
            raise ScenarioError(f"{item!r}: {key}={raw!r} is not {expected}") from None
        if isinstance(values[key], float) and not math.isfinite(values[key]):
            raise ScenarioError(f"{item!r}: {key}={raw!r} is not a finite number")
    for key, choices in _CHOICES.get(kind, {}).items():
        if key in values and values[key] not in choices:
            raise ScenarioError(f"{item!r}: {key}={values[key]!r} is not one of {', '.join(choices)}")
    for key, (low, high) in _RANGES.get(kind, {}).items():
        if key in values and not low <= values[key] <= high:
            raise ScenarioError(f"{item!r}: {key}={_show(values[key])} is outside "
                                f"[{_show(low)}, {_show(high)}]")
    missing = _REQUIRED.get(kind, set()) - set(values)
    if missing:
        raise ScenarioError(f"{item!r}: missing {', '.join(sorted(missing))}")
    return kind, values


def parse_scenario(specs: str | Iterable[str]) -> Scenario:
    """Parse one spec string or several (their items are combined)."""
    if isinstance(specs, str):
        specs = [specs]
    items = [i.strip() for spec in specs for i in spec.split("+") if i.strip()]
    fields: dict = {}
    pushes, payloads, terrains = [], [], []
    for item in items:
        kind, v = _parse_item(item)
        if kind in ("flat", "uneven", "slope"):
            terrains.append(kind)
            fields["terrain"] = kind
            if kind == "uneven":
                if v["h"] < 0:
                    raise ScenarioError(f"{item!r}: h must be >= 0")
                fields.update(uneven_height_m=v["h"], uneven_seed=v.get("seed", 0))
            elif kind == "slope":
                if not -45.0 < v["deg"] < 45.0:
                    raise ScenarioError(f"{item!r}: deg must be within (-45, 45)")
                fields["slope_deg"] = v["deg"]
        elif kind == "friction":
            if v["mu"] <= 0:
                raise ScenarioError(f"{item!r}: mu must be > 0")
            fields["friction"] = v["mu"]
        elif kind == "push":
            dur = v.get("dur")
            if dur is not None and dur <= 0:
                raise ScenarioError(f"{item!r}: dur must be > 0 (omit it for a continuous push)")
            pushes.append(PushEvent((v.get("fx", 0.0), v.get("fy", 0.0), v.get("fz", 0.0)),
                                    v.get("t", 0.0), dur, v.get("frame", "world")))
        elif kind == "start":
            fields["initial_yaw_deg"] = v["yaw"]
        elif kind == "motors":
            if not v:
                raise ScenarioError(f"{item!r}: give strength=.. and/or damping=..")
            if "strength" in v:
                fields["motor_strength"] = v["strength"]
            if "damping" in v:
                fields["joint_damping"] = v["damping"]
        elif kind == "payload":
            if v["kg"] < 0:
                raise ScenarioError(f"{item!r}: kg must be >= 0")
            payloads.append(PayloadEvent(v["kg"], (v.get("x", 0.0), v.get("y", 0.0), v.get("z", 0.0)),
                                         v.get("t", 0.0)))
    if len(terrains) > 1:
        raise ScenarioError(f"only one terrain may be given, got {', '.join(terrains)}")
    return Scenario(pushes=tuple(pushes), payloads=tuple(payloads), **fields)
