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
- **Head.** ``head = FE EF``, ``level_flag = 0xFF`` (low-level control) on every LowCmd
  (and a LowCmd without that head is refused); a LowState's head is not checked: Unitree's
  simulator leaves it 00 00.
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


_BIT_REVERSED_LIST = _BIT_REVERSED.tolist()
_BIT_REVERSED_TABLE = _BIT_REVERSED.tobytes()  # for bytes.translate


def _reverse32(value: int) -> int:
    """``value``'s 32 bits in reverse order: its big-endian bytes, each bit-reversed, read
    little-endian."""
    return int.from_bytes(bytes([_BIT_REVERSED_LIST[b] for b in value.to_bytes(4, "big")]), "little")


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 of ``data`` (check value of b"123456789": 0x0376E6E7).

    zlib computes the reflected CRC-32 (same polynomial, init 0xFFFFFFFF, final XOR
    0xFFFFFFFF); run over bit-reversed bytes its register is the bit-reversed register of
    the plain CRC."""
    return _reverse32(zlib.crc32(bytes(data).translate(_BIT_REVERSED_TABLE)) ^ 0xFFFFFFFF)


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


class _Codec:
    """Precomputed indices of one message's wire payload, so that encoding, decoding and
    the CRC are a few numpy gathers each (~10 us, against ~80 us field by field)."""

    def __init__(self, message: str) -> None:
        self.message = message
        self.wire, c = layout(message, "xcdr1"), layout(message, "c")
        self.size = self.wire.size
        # CRC: the wire byte behind each byte of the C struct's words but the last, each
        # word's bytes most significant first; padding reads the zero byte appended at the
        # payload's end (index ``size``).
        source = np.full(c.size, self.size, dtype=np.int64)
        source[c.byte_index] = self.wire.byte_index
        self.crc_gather = source[:-4].reshape(-1, 4)[:, ::-1].ravel()
        self.crc_word = self._index("crc", 4)[0]
        self.head = self._index("head", 1)

    def _index(self, path: str, itemsize: int) -> np.ndarray:
        """Indices of field ``path`` in a view of the payload as ``itemsize``-byte items."""
        offsets = self.wire.fields[path].offsets
        if np.any(offsets % itemsize):
            raise ValueError(f"{self.message}.{path} is not {itemsize}-byte aligned")
        return offsets // itemsize

    def motor_floats(self, prefix: str, names: tuple[str, ...]) -> np.ndarray:
        """float32 indices of the leg motors' ``names`` fields, field after field."""
        return np.concatenate([self._index(f"{prefix}.{name}", 4)[:C.NUM_JOINTS] for name in names])

    def payload(self, buf: bytes, check_head: bool) -> np.ndarray:
        """The payload bytes of a serialized message (uint8, a view), checked (the head too
        where ``check_head``)."""
        if len(buf) < 4 or buf[0] != 0x00 or buf[1] != 0x01:
            raise UnitreeFrameError(f"{self.message}: not little-endian XCDR1")
        # The middleware may pad a sample to a multiple of 4 bytes.
        if not self.size <= len(buf) - 4 < self.size + 4:
            raise UnitreeFrameError(f"{self.message} of {len(buf) - 4} payload bytes (expected {self.size})")
        raw = np.frombuffer(buf, np.uint8, self.size, 4)
        if check_head and (raw[self.head[0]] != HEAD[0] or raw[self.head[1]] != HEAD[1]):
            raise UnitreeFrameError(f"{self.message}: head {raw[self.head].tobytes().hex()} is not fe ef")
        return raw

    def crc(self, raw: np.ndarray) -> int:
        """The CRC of payload bytes ``raw`` (uint8, ``size``)."""
        padded = np.empty(self.size + 1, np.uint8)
        padded[:-1], padded[-1] = raw, 0
        return crc32_mpeg2(padded[self.crc_gather].tobytes())

    def check_crc(self, raw: np.ndarray, only_if_filled: bool) -> None:
        crc = int(raw[4 * self.crc_word:4 * self.crc_word + 4].view("<u4")[0])
        if only_if_filled and crc == 0:
            return
        expected = self.crc(raw)
        if crc != expected:
            raise UnitreeCrcError(f"{self.message} CRC {crc:#010x} != {expected:#010x}")

    def seal(self, payload: bytearray) -> bytes:
        """Fill in the CRC of ``payload`` and return the serialized message."""
        raw = np.frombuffer(payload, np.uint8)
        raw.view("<u4")[self.crc_word] = self.crc(raw)
        return _ENCAPSULATION_LE + bytes(payload)


def message_crc(payload: bytes, message: str) -> int:
    """The CRC a wire payload of ``message`` ("LowCmd" / "LowState") should carry."""
    return _codec(message).crc(np.frombuffer(payload, np.uint8, layout(message, "xcdr1").size))


_CMD_FLOATS = ("q", "dq", "tau", "kp", "kd")
_STATE_MOTOR_FLOATS = ("q", "dq", "ddq", "tau_est")
_IMU_FLOATS = (("quaternion", 4), ("gyroscope", 3), ("accelerometer", 3), ("rpy", 3))


@functools.lru_cache(maxsize=None)
def _codec(message: str) -> _Codec:
    codec = _Codec(message)
    wire = codec.wire
    template = bytearray(wire.size)
    wire.write(template, "head", HEAD)
    wire.write(template, "level_flag", LEVEL_FLAG_LOW)
    if message == "LowCmd":
        # Every motor slot at its stop values, servo mode, zero gains (the 8 unused stay so).
        wire.write(template, "motor_cmd.mode", MOTOR_MODE_SERVO)
        wire.write(template, "motor_cmd.q", POS_STOP_F)
        wire.write(template, "motor_cmd.dq", VEL_STOP_F)
        codec.floats = codec.motor_floats("motor_cmd", _CMD_FLOATS)
        codec.mode = wire.fields["motor_cmd.mode"].offsets[:C.NUM_JOINTS]
    else:
        imu = [codec._index(f"imu_state.{name}", 4) for name, _ in _IMU_FLOATS]
        codec.floats = np.concatenate([codec.motor_floats("motor_state", _STATE_MOTOR_FLOATS), *imu])
        codec.mode = wire.fields["motor_state.mode"].offsets[:C.NUM_JOINTS]
        codec.tick_word = codec._index("tick", 4)[0]
    codec.template = bytes(template)
    return codec


# ----------------------------------------------------------------------------- LowCmd


def encode_lowcmd(cmd: MotorCommand) -> bytes:
    """MotorCommand -> serialized ``unitree_go/LowCmd`` (XCDR1, CRC filled in).

    The command is sent as it is: limits are the LLC's business (``safety``)."""
    codec = _codec("LowCmd")
    payload = bytearray(codec.template)
    np.frombuffer(payload, "<f4")[codec.floats] = np.concatenate(
        [np.asarray(getattr(cmd, name), dtype=float).reshape(C.NUM_JOINTS) for name in _CMD_FLOATS])
    np.frombuffer(payload, np.uint8)[codec.mode] = cmd.mode
    return codec.seal(payload)


def decode_lowcmd(buf: bytes, check_crc: bool = True) -> MotorCommand:
    """Serialized ``unitree_go/LowCmd`` -> MotorCommand of the 12 leg motors (tick 0, stamp 0:
    the interface has neither).  A stop value disables its term of the PD law (kp or kd
    0).  Raises UnitreeFrameError / UnitreeCrcError."""
    codec = _codec("LowCmd")
    raw = codec.payload(buf, check_head=True)
    if check_crc:
        codec.check_crc(raw, only_if_filled=False)
    q, dq, tau, kp, kd = raw.view("<f4")[codec.floats].astype(float).reshape(5, C.NUM_JOINTS)
    no_position = q >= _POS_STOP_THRESHOLD
    no_velocity = dq >= _VEL_STOP_THRESHOLD
    kp[no_position], q[no_position] = 0.0, 0.0
    kd[no_velocity], dq[no_velocity] = 0.0, 0.0
    return MotorCommand(q=q, dq=dq, tau=tau, kp=kp, kd=kd, mode=raw[codec.mode].astype(int))


# ----------------------------------------------------------------------------- LowState


def encode_lowstate(data: LowStateData, tick_ms: int = 0) -> bytes:
    """LowStateData -> serialized ``unitree_go/LowState`` with its CRC (the robot's side;
    the project's bridge in unitree mode).  Foot forces stay 0, as Unitree's simulator
    leaves them; ``tick_ms`` goes into ``tick``."""
    codec = _codec("LowState")
    payload = bytearray(codec.template)
    zeros = np.zeros(C.NUM_JOINTS)
    parts = [np.asarray(v if v is not None else zeros, dtype=float).ravel()
             for v in (data.q, data.dq, data.ddq, data.tau_est)]
    parts += [np.asarray(data.quaternion, dtype=float), np.asarray(data.gyroscope, dtype=float),
              np.asarray(data.accelerometer, dtype=float),
              np.zeros(3) if data.rpy is None else np.asarray(data.rpy, dtype=float)]
    words = np.frombuffer(payload, "<f4")
    words[codec.floats] = np.concatenate(parts)
    words.view("<u4")[codec.tick_word] = int(tick_ms) & 0xFFFFFFFF
    np.frombuffer(payload, np.uint8)[codec.mode] = MOTOR_MODE_SERVO if data.motor_mode is None else data.motor_mode
    return codec.seal(payload)


def decode_lowstate(buf: bytes, tick: int, stamp: float, check_crc: bool = True) -> LowStateData:
    """Serialized ``unitree_go/LowState`` -> LowStateData of the 12 leg motors, with the
    caller's ``tick`` and ``stamp`` (s) (the message's own tick is not relied on).

    The CRC is checked where the sender filled it in (non-zero); the head is not (Unitree's
    simulator leaves it 0).  No foot force is
    returned (sensor units, 0 in Unitree's simulator).  Raises UnitreeFrameError /
    UnitreeCrcError."""
    codec = _codec("LowState")
    raw = codec.payload(buf, check_head=False)
    if check_crc:
        codec.check_crc(raw, only_if_filled=True)
    values = raw.view("<f4")[codec.floats].astype(float)
    n = C.NUM_JOINTS
    q, dq, ddq, tau_est = values[:4 * n].reshape(4, n)
    imu = values[4 * n:]
    return LowStateData(
        tick=tick, stamp=stamp, q=q, dq=dq, ddq=ddq, tau_est=tau_est,
        motor_mode=raw[codec.mode].astype(int), quaternion=imu[0:4], gyroscope=imu[4:7],
        accelerometer=imu[7:10], rpy=imu[10:13], foot_force=None)
