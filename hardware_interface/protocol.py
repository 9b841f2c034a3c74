"""The PC <-> Teensy serial protocol (see docs/protocol.md): COBS frames with a CRC-16/CCITT-FALSE.

A frame on the wire is COBS(body + crc) followed by a 0x00 delimiter, where
body = version (u8) | type (u8) | sequence (u16) | payload, little-endian, and crc = CRC-16/CCITT-FALSE
of body (u16). Pure Python, no pydrake.
"""

import binascii
import dataclasses
import enum
import struct

VERSION = 2
NUM_SLIDERS = 9


class ProtocolError(ValueError):
    """A frame that cannot be decoded (bad COBS, CRC, version, type or length)."""


class MsgType(enum.IntEnum):
    SETPOINT = 1  # PC -> device: 9 slider positions [m] and the valve, streamed at a fixed rate
    STATUS = 2  # device -> PC: positions, faults, state, last applied set-point sequence
    COMMAND = 3  # PC -> device: a stateful command, answered by ACK or NAK
    ACK = 4
    NAK = 5


class Command(enum.IntEnum):
    ENABLE = 1
    DISABLE = 2
    HOME = 3
    ESTOP = 4
    CLEAR_FAULT = 5
    ZERO = 6  # the tables stand at home (parked): zero them where they stand


class Fault(enum.IntFlag):
    NONE = 0
    WATCHDOG = 1  # no valid frame for the watchdog time: sliders stopped, latched until CLEAR_FAULT
    ESTOP = 2
    OUT_OF_TRAVEL = 4  # a set-point outside travel was refused
    TOO_FAST = 8  # a set-point farther than max_jump from the slider was refused (a jump)
    NOT_HOMED = 16
    HOME_FAILED = 32  # a switch did not close (or open) within its distance while homing: latched


class NakReason(enum.IntEnum):
    UNKNOWN_COMMAND = 1
    FAULT_LATCHED = 2  # e.g. ENABLE while a fault is latched
    NOT_HOMED = 3
    BUSY = 4  # HOME or ZERO while enabled (or ZERO while homing)


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF); check value 0x29B1 for b"123456789"."""
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing (no delimiter). A run of 254 non-zero bytes that ends the data
    ends the frame too: no empty block follows it (the canonical form)."""
    out = bytearray()
    block = bytearray()
    full_block_last = False
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
            full_block_last = False
        else:
            block.append(byte)
            full_block_last = False
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
                full_block_last = True
    if not full_block_last:
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ProtocolError(f"zero byte inside a COBS frame at byte {i}")
        end = i + code
        if end > n:
            raise ProtocolError(f"COBS block of {code - 1} bytes runs past the frame's end")
        block = data[i + 1 : end]
        if 0 in block:
            raise ProtocolError("zero byte inside a COBS frame")
        out += block
        i = end
        if code < 255 and i < n:
            out.append(0)
    return bytes(out)


@dataclasses.dataclass(frozen=True)
class Setpoint:
    positions: tuple  # 9 slider positions [m]
    valve: bool = False

    def pack(self) -> bytes:
        if len(self.positions) != NUM_SLIDERS:
            raise ProtocolError(f"a set-point has {NUM_SLIDERS} positions; got {len(self.positions)}")
        return struct.pack(f"<{NUM_SLIDERS}fB", *self.positions, int(self.valve))

    @classmethod
    def unpack(cls, payload: bytes) -> "Setpoint":
        values = struct.unpack(f"<{NUM_SLIDERS}fB", payload)
        return cls(tuple(values[:NUM_SLIDERS]), bool(values[NUM_SLIDERS]))


@dataclasses.dataclass(frozen=True)
class Status:
    positions: tuple  # 9 measured slider positions [m]
    faults: int
    enabled: bool
    homed: bool
    valve_open: bool
    applied_sequence: int  # sequence of the last set-point applied
    received_frames: int
    bad_frames: int
    homing: bool = False
    end_stops: int = 0  # bit i: slider i's end-stop switch is closed
    home_failed: int = 0  # bit i: slider i's switch failed the last homing

    def pack(self) -> bytes:
        flags = int(self.enabled) | int(self.homed) << 1 | int(self.valve_open) << 2 | int(self.homing) << 3
        return struct.pack(
            _STATUS,
            *self.positions,
            self.faults,
            flags,
            self.applied_sequence,
            self.received_frames,
            self.bad_frames,
            self.end_stops,
            self.home_failed,
        )

    @classmethod
    def unpack(cls, payload: bytes) -> "Status":
        v = struct.unpack(_STATUS, payload)
        faults, flags, applied, received, bad, end_stops, home_failed = v[NUM_SLIDERS:]
        return cls(
            tuple(v[:NUM_SLIDERS]), faults, bool(flags & 1), bool(flags & 2), bool(flags & 4), applied,
            received, bad, bool(flags & 8), end_stops, home_failed,
        )  # fmt: skip

    def sliders(self, mask: int) -> list[int]:
        """The sliders (1-9) whose bits are set in ``mask`` (``end_stops``, ``home_failed``)."""
        return [i + 1 for i in range(NUM_SLIDERS) if mask >> i & 1]


_STATUS = f"<{NUM_SLIDERS}fHBHIIHH"


PAYLOAD_SIZES = {
    MsgType.SETPOINT: struct.calcsize(f"<{NUM_SLIDERS}fB"),
    MsgType.STATUS: struct.calcsize(_STATUS),
    MsgType.COMMAND: 1,  # command id
    MsgType.ACK: 3,  # acknowledged sequence (u16), command id
    MsgType.NAK: 4,  # refused sequence (u16), command id, reason
}


@dataclasses.dataclass(frozen=True)
class Message:
    type: MsgType
    sequence: int
    payload: bytes


def encode(msg_type: MsgType, sequence: int, payload: bytes) -> bytes:
    """One wire frame, delimiter included."""
    if len(payload) != PAYLOAD_SIZES[msg_type]:
        raise ProtocolError(
            f"{msg_type.name} payload is {len(payload)} bytes; {PAYLOAD_SIZES[msg_type]} expected"
        )
    body = struct.pack("<BBH", VERSION, int(msg_type), sequence & 0xFFFF) + payload
    return cobs_encode(body + struct.pack("<H", crc16(body))) + b"\x00"


def decode(frame: bytes) -> Message:
    """A message from one frame (without its delimiter); raises ProtocolError for anything invalid."""
    raw = cobs_decode(frame)
    if len(raw) < 6:
        raise ProtocolError(f"frame of {len(raw)} bytes is too short")
    body, (crc,) = raw[:-2], struct.unpack("<H", raw[-2:])
    if crc16(body) != crc:
        raise ProtocolError("CRC mismatch")
    version, type_id, sequence = struct.unpack("<BBH", body[:4])
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}; this side speaks {VERSION}")
    try:
        msg_type = MsgType(type_id)
    except ValueError as e:
        raise ProtocolError(f"unknown message type {type_id}") from e
    payload = body[4:]
    if len(payload) != PAYLOAD_SIZES[msg_type]:
        raise ProtocolError(
            f"{msg_type.name} payload is {len(payload)} bytes; {PAYLOAD_SIZES[msg_type]} expected"
        )
    return Message(msg_type, sequence, payload)


class FrameReader:
    """Splits a byte stream at 0x00 delimiters; yields decoded messages and counts bad frames."""

    MAX_FRAME = 512

    def __init__(self):
        self._buffer = bytearray()
        self.bad_frames = 0
        self.good_frames = 0

    def feed(self, data: bytes) -> list[Message]:
        out = []
        self._buffer += data
        while True:
            end = self._buffer.find(b"\x00")
            if end < 0:
                if len(self._buffer) > self.MAX_FRAME:  # garbage without a delimiter
                    self._buffer.clear()
                    self.bad_frames += 1
                return out
            frame = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            if not frame:
                continue
            try:
                out.append(decode(frame))
                self.good_frames += 1
            except ProtocolError:
                self.bad_frames += 1
