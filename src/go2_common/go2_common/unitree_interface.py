"""The Go2's own low-level interface (unitree_sdk2 DDS): ``unitree_go/LowCmd`` on ``/lowcmd``
(DDS ``rt/lowcmd``) and ``unitree_go/LowState`` on ``/lowstate`` (``rt/lowstate``).

What the robot (and Unitree's simulator) expects, and how this module meets it:

- **Layout.** The messages are ``@final`` structs in XCDR1 little endian: every primitive
  aligned to its size from the first byte after the 4-byte encapsulation header, no
  padding at the end of a struct (LowCmd: 808 bytes of payload).  ``Layout`` derives the
  byte offset of every field from the ROS-generated classes of ``unitree_go`` (so the
  ``.msg`` files stay the one definition), for that wire packing and for the C struct
  packing (natural alignment relative to each struct, trailing padding: LowCmd 812 bytes,
  LowState 1180), and reads and writes whole fields with numpy views.
- **CRC.** ``crc`` is CRC-32/MPEG-2 (poly 0x04C11DB7, init 0xFFFFFFFF, not reflected, no
  final XOR) over the *C struct*'s first ``size / 4 - 1`` little-endian 32-bit words, each
  word fed most significant bit first -- unitree_sdk2's ``crc32_core``.  It is not taken
  over the wire bytes.  ``crc32_mpeg2`` computes it with zlib's table-driven CRC-32 on
  bit-reversed input (the reflected and the plain CRC are mirror images).
- **Motors.** 20 entries, the first 12 the legs in the stack's own order (FR, FL, RR, RL x
  hip, thigh, calf); the 8 unused ones carry servo mode with the stop values
  ``POS_STOP_F`` / ``VEL_STOP_F`` and zero gains, as unitree_sdk2's examples initialise them.
  A received stop value means "no target": that term of the PD law is off.
- **Head.** ``head = FE EF``, ``level_flag = 0xFF`` (low-level control).
- **Foot forces** are int16 sensor readings, not newtons, and Unitree's simulator leaves
  them 0 (and ``tick`` 0): ``decode_lowstate`` returns no foot force, so the estimator
  uses its gait schedule for contact, and the caller supplies tick and stamp.

Anything that does not decode raises ``UnitreeFrameError`` (a ``CdrLayoutError``: the nodes
count and log it); a LowState whose filled-in CRC does not match raises ``UnitreeCrcError``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import zlib

import numpy as np

from go2_common import constants as C
from go2_common.fast_cdr import CdrLayoutError
from go2_common.types import MOTOR_MODE_SERVO, LowStateData, MotorCommand

#: Motor entries in LowCmd / LowState; the first ``C.NUM_JOINTS`` are the legs.
NUM_MOTOR_SLOTS = 20
#: unitree_sdk2's "no position target" / "no velocity target" values.
POS_STOP_F = 2.146e9
VEL_STOP_F = 16000.0
#: A received q / dq at or above these (float32 of the stop values, with margin) is a stop value.
_POS_STOP_THRESHOLD = 1.0e9
_VEL_STOP_THRESHOLD = 1.0e4
HEAD = (0xFE, 0xEF)
LEVEL_FLAG_LOW = 0xFF
#: DDS encapsulation header of XCDR1 little endian (CDR_LE).
_ENCAPSULATION_LE = b"\x00\x01\x00\x00"

_PRIMITIVES = {"uint8": "u1", "octet": "u1", "int8": "i1", "uint16": "<u2", "int16": "<i2",
               "uint32": "<u4", "int32": "<i4", "float": "<f4", "float32": "<f4",
               "uint64": "<u8", "int64": "<i8", "double": "<f8", "float64": "<f8"}


class UnitreeFrameError(CdrLayoutError):
    """Bytes that are not the expected unitree_go message."""


class UnitreeCrcError(UnitreeFrameError):
    """A message whose CRC field does not match its contents."""


# ----------------------------------------------------------------------------- CRC

_BIT_REVERSED = np.array([int(f"{b:08b}"[::-1], 2) for b in range(256)], dtype=np.uint8)


def _reverse32(value: int) -> int:
    return int(f"{value:032b}"[::-1], 2)


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 of ``data`` (check value of b"123456789": 0x0376E6E7).

    zlib computes the reflected CRC-32 (same polynomial, init 0xFFFFFFFF, final XOR
    0xFFFFFFFF); run over bit-reversed bytes its register is the bit-reversed register of
    the plain CRC."""
    mirrored = _BIT_REVERSED[np.frombuffer(data, np.uint8)].tobytes()
    return _reverse32(zlib.crc32(mirrored) ^ 0xFFFFFFFF)


def crc32_core(c_struct: bytes) -> int:
    """unitree_sdk2's CRC of a message: over the C struct's 32-bit little-endian words but
    the last (the crc field itself), each word most significant bit first."""
    if len(c_struct) % 4:
        raise ValueError(f"a C struct of {len(c_struct)} bytes is not whole 32-bit words")
    words = np.frombuffer(c_struct, np.uint8)[:-4].reshape(-1, 4)[:, ::-1]
    return crc32_mpeg2(words.tobytes())


# ----------------------------------------------------------------------------- layouts


@dataclasses.dataclass(frozen=True)
class Field:
    """One primitive field (or array of them) of a message, flattened: ``path`` like
    ``motor_cmd.q`` (one value per motor slot) or ``imu_state.quaternion``."""

    path: str
    dtype: np.dtype
    offsets: np.ndarray  #: (n,) byte offsets in the payload, one per value


def _ros_class(type_name: str):
    package, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _members(cls) -> list[tuple[str, str, int | None]]:
    """(name, element type, array length or None) of a ROS message class, in .msg order."""
    out = []
    for name, text in cls.get_fields_and_field_types().items():
        base, _, count = text.partition("[")
        out.append((name, base, int(count[:-1]) if count else None))
    return out


def _c_alignment(cls) -> int:
    align = 1
    for _, base, _ in _members(cls):
        align = max(align, _c_alignment(_ros_class(base)) if "/" in base
                    else np.dtype(_PRIMITIVES[base]).itemsize)
    return align


class Layout:
    """Byte offsets of every primitive of a unitree_go message, in one packing.

    ``packing`` ``"xcdr1"``: the DDS wire payload (alignment from the payload's start,
    no trailing padding); ``"c"``: the C struct (alignment within each struct, struct
    size a multiple of its alignment), over which the CRC is taken.
    """

    def __init__(self, ros_class, packing: str) -> None:
        if packing not in ("xcdr1", "c"):
            raise ValueError(f"packing must be 'xcdr1' or 'c', not {packing!r}")
        self.packing = packing
        self.name = ros_class.__name__
        offsets: dict[str, list[int]] = {}
        dtypes: dict[str, np.dtype] = {}
        self.size = self._place(ros_class, 0, "", offsets, dtypes)
        self.fields = {path: Field(path, dtypes[path], np.array(offs, dtype=np.int64))
                       for path, offs in offsets.items()}

    def _place(self, cls, offset: int, prefix: str, offsets: dict, dtypes: dict) -> int:
        """Lay out ``cls`` from ``offset``; return the offset after it."""
        start = offset
        if self.packing == "c":
            align = _c_alignment(cls)
            offset = start = -(-offset // align) * align
        for name, base, count in _members(cls):
            path = prefix + name
            for _ in range(count or 1):
                if "/" in base:
                    offset = self._place(_ros_class(base), offset, path + ".", offsets, dtypes)
                    continue
                dtype = np.dtype(_PRIMITIVES[base])
                size = dtype.itemsize
                offset = -(-offset // size) * size
                offsets.setdefault(path, []).append(offset)
                dtypes[path] = dtype
                offset += size
        if self.packing == "c":
            align = _c_alignment(cls)
            offset = start + -(-(offset - start) // align) * align
        return offset

    def read(self, payload: bytes, path: str) -> np.ndarray:
        """The values of field ``path`` from ``payload`` (a copy)."""
        f = self.fields[path]
        return np.frombuffer(payload, f.dtype, self.size // f.dtype.itemsize)[f.offsets // f.dtype.itemsize]

    def write(self, payload: bytearray, path: str, values) -> None:
        """Write ``values`` (scalar or one per offset) into field ``path`` of ``payload``."""
        f = self.fields[path]
        view = np.frombuffer(payload, f.dtype, self.size // f.dtype.itemsize)
        view[f.offsets // f.dtype.itemsize] = values

    @functools.cached_property
    def byte_index(self) -> np.ndarray:
        """Payload index of every byte of every field, fields in .msg order (padding left out)."""
        parts = [(f.offsets[:, None] + np.arange(f.dtype.itemsize)).ravel() for f in self.fields.values()]
        return np.concatenate(parts)

    def convert(self, payload: bytes, other: "Layout") -> bytes:
        """The same message, re-packed from this layout into ``other``'s (padding zero)."""
        out = np.zeros(other.size, np.uint8)
        out[other.byte_index] = np.frombuffer(payload, np.uint8, self.size)[self.byte_index]
        return out.tobytes()


@functools.lru_cache(maxsize=None)
def layout(message: str, packing: str) -> Layout:
    """The cached ``Layout`` of ``unitree_go/<message>`` (e.g. ``"LowCmd"``)."""
    return Layout(_ros_class(f"unitree_go/{message}"), packing)


def _payload(buf: bytes, wire: Layout) -> memoryview:
    if len(buf) < 4 or bytes(buf[:2]) != _ENCAPSULATION_LE[:2]:
        raise UnitreeFrameError(f"{wire.name}: not little-endian XCDR1")
    # The middleware may pad a sample to a multiple of 4 bytes.
    if not wire.size <= len(buf) - 4 < wire.size + 4:
        raise UnitreeFrameError(f"{wire.name} of {len(buf) - 4} payload bytes (expected {wire.size})")
    return memoryview(buf)[4:4 + wire.size]


def _check_head(payload, wire: Layout) -> None:
    head = wire.read(payload, "head")
    if tuple(head) != HEAD:
        raise UnitreeFrameError(f"{wire.name}: head {bytes(head).hex()} is not fe ef")


def message_crc(payload: bytes, message: str) -> int:
    """The CRC a wire payload of ``message`` ("LowCmd" / "LowState") should carry."""
    wire, c = layout(message, "xcdr1"), layout(message, "c")
    return crc32_core(wire.convert(payload, c))


# ----------------------------------------------------------------------------- LowCmd


@functools.lru_cache(maxsize=None)
def _lowcmd_template() -> bytes:
    """A LowCmd payload with the head set and every motor slot at its stop values."""
    wire = layout("LowCmd", "xcdr1")
    out = bytearray(wire.size)
    wire.write(out, "head", HEAD)
    wire.write(out, "level_flag", LEVEL_FLAG_LOW)
    wire.write(out, "motor_cmd.mode", MOTOR_MODE_SERVO)
    wire.write(out, "motor_cmd.q", POS_STOP_F)
    wire.write(out, "motor_cmd.dq", VEL_STOP_F)
    return bytes(out)


def encode_lowcmd(cmd: MotorCommand) -> bytes:
    """MotorCommand -> serialized ``unitree_go/LowCmd`` (XCDR1, CRC filled in).

    The command is sent as it is: limits are the LLC's business (``safety``)."""
    wire = layout("LowCmd", "xcdr1")
    payload = bytearray(_lowcmd_template())
    n = C.NUM_JOINTS
    for name in ("q", "dq", "tau", "kp", "kd"):
        f = wire.fields[f"motor_cmd.{name}"]
        view = np.frombuffer(payload, f.dtype, wire.size // 4)
        view[f.offsets[:n] // 4] = getattr(cmd, name)
    f = wire.fields["motor_cmd.mode"]
    np.frombuffer(payload, np.uint8)[f.offsets[:n]] = cmd.mode
    wire.write(payload, "crc", message_crc(bytes(payload), "LowCmd"))
    return _ENCAPSULATION_LE + bytes(payload)


def decode_lowcmd(buf: bytes, check_crc: bool = True) -> MotorCommand:
    """Serialized ``unitree_go/LowCmd`` -> MotorCommand of the 12 leg motors (tick 0, stamp 0:
    the interface has neither).  A stop value disables its term of the PD law (kp or kd
    0).  Raises UnitreeFrameError / UnitreeCrcError."""
    wire = layout("LowCmd", "xcdr1")
    payload = _payload(buf, wire)
    _check_head(payload, wire)
    if check_crc:
        crc, expected = int(wire.read(payload, "crc")[0]), message_crc(bytes(payload), "LowCmd")
        if crc != expected:
            raise UnitreeCrcError(f"LowCmd CRC {crc:#010x} != {expected:#010x}")
    n = C.NUM_JOINTS
    values = {name: wire.read(payload, f"motor_cmd.{name}")[:n].astype(float)
              for name in ("q", "dq", "tau", "kp", "kd")}
    no_position = values["q"] >= _POS_STOP_THRESHOLD
    no_velocity = values["dq"] >= _VEL_STOP_THRESHOLD
    values["kp"][no_position], values["q"][no_position] = 0.0, 0.0
    values["kd"][no_velocity], values["dq"][no_velocity] = 0.0, 0.0
    return MotorCommand(mode=wire.read(payload, "motor_cmd.mode")[:n].astype(int), **values)


# ----------------------------------------------------------------------------- LowState


@functools.lru_cache(maxsize=None)
def _lowstate_template() -> bytes:
    wire = layout("LowState", "xcdr1")
    out = bytearray(wire.size)
    wire.write(out, "head", HEAD)
    wire.write(out, "level_flag", LEVEL_FLAG_LOW)
    return bytes(out)


def encode_lowstate(data: LowStateData, tick_ms: int = 0) -> bytes:
    """LowStateData -> serialized ``unitree_go/LowState`` with its CRC (the robot's side;
    the project's bridge in unitree mode).  Foot forces stay 0, as Unitree's simulator
    leaves them; ``tick_ms`` goes into ``tick``."""
    wire = layout("LowState", "xcdr1")
    payload = bytearray(_lowstate_template())
    n = C.NUM_JOINTS
    for name, value in (("q", data.q), ("dq", data.dq), ("ddq", data.ddq), ("tau_est", data.tau_est)):
        if value is not None:
            f = wire.fields[f"motor_state.{name}"]
            np.frombuffer(payload, f.dtype, wire.size // 4)[f.offsets[:n] // 4] = value
    mode = MOTOR_MODE_SERVO if data.motor_mode is None else data.motor_mode
    np.frombuffer(payload, np.uint8)[wire.fields["motor_state.mode"].offsets[:n]] = mode
    wire.write(payload, "imu_state.quaternion", data.quaternion)
    wire.write(payload, "imu_state.gyroscope", data.gyroscope)
    wire.write(payload, "imu_state.accelerometer", data.accelerometer)
    if data.rpy is not None:
        wire.write(payload, "imu_state.rpy", data.rpy)
    wire.write(payload, "tick", int(tick_ms) & 0xFFFFFFFF)
    wire.write(payload, "crc", message_crc(bytes(payload), "LowState"))
    return _ENCAPSULATION_LE + bytes(payload)


def decode_lowstate(buf: bytes, tick: int, stamp: float, check_crc: bool = True) -> LowStateData:
    """Serialized ``unitree_go/LowState`` -> LowStateData of the 12 leg motors, with the
    caller's ``tick`` and ``stamp`` (s) (the message's own tick is not relied on).

    The CRC is checked where the sender filled it in (non-zero).  No foot force is
    returned (sensor units, 0 in Unitree's simulator).  Raises UnitreeFrameError /
    UnitreeCrcError."""
    wire = layout("LowState", "xcdr1")
    payload = _payload(buf, wire)
    _check_head(payload, wire)
    if check_crc:
        crc = int(wire.read(payload, "crc")[0])
        if crc:
            expected = message_crc(bytes(payload), "LowState")
            if crc != expected:
                raise UnitreeCrcError(f"LowState CRC {crc:#010x} != {expected:#010x}")
    n = C.NUM_JOINTS
    motor = {name: wire.read(payload, f"motor_state.{name}")[:n].astype(float)
             for name in ("q", "dq", "ddq", "tau_est")}
    return LowStateData(
        tick=tick, stamp=stamp, q=motor["q"], dq=motor["dq"], ddq=motor["ddq"],
        tau_est=motor["tau_est"], motor_mode=wire.read(payload, "motor_state.mode")[:n].astype(int),
        quaternion=wire.read(payload, "imu_state.quaternion").astype(float),
        gyroscope=wire.read(payload, "imu_state.gyroscope").astype(float),
        accelerometer=wire.read(payload, "imu_state.accelerometer").astype(float),
        rpy=wire.read(payload, "imu_state.rpy").astype(float), foot_force=None)
