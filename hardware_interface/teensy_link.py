"""The PC side of the Teensy serial link: a port opened exclusively, a reader thread, write timeouts,
reconnection after an unplug, ACK/NAK commands with retries, counters, and a log of every frame.

Teensy 4 USB serial ignores the baud rate; opening it at 134 baud reboots it into its bootloader, so
that rate is refused here.
"""

import contextlib
import dataclasses
import threading
import time
from pathlib import Path

import serial
import serial.tools.list_ports

from hardware_interface.protocol import (
    Command,
    Fault,
    FrameReader,
    Message,
    MsgType,
    NakReason,
    Setpoint,
    Status,
    encode,
)

TEENSY_USB_ID = (0x16C0, 0x0483)


class LinkError(RuntimeError):
    """The Teensy cannot be found, opened or reached."""


class CommandRefusedError(LinkError):
    """The device answered NAK."""

    def __init__(self, command: Command, reason: int):
        try:
            name = NakReason(reason).name
        except ValueError:
            name = str(reason)
        super().__init__(f"the Teensy refused {command.name}: {name}")
        self.command, self.reason = command, reason


class HomingError(LinkError):
    """A homing that ended with the tables not homed."""


def find_teensy() -> str:
    """The device path of the first serial port with the Teensy's USB id."""
    for port in serial.tools.list_ports.comports():
        if (port.vid, port.pid) == TEENSY_USB_ID:
            return port.device
    raise LinkError("no Teensy found (USB id 16c0:0483); connect it or give --port PATH")


@dataclasses.dataclass
class LinkCounters:
    frames_sent: int = 0
    frames_received: int = 0
    bad_frames: int = 0
    status_gaps: int = 0
    """Status frames missed, from gaps in the device's own status sequence numbers."""
    write_timeouts: int = 0
    reconnects: int = 0
    command_retries: int = 0


class TeensyLink:
    """Talks to the Teensy (or its emulator) on ``port`` (a path; None finds the Teensy by USB id)."""

    def __init__(
        self,
        port: str | None = None,
        *,
        baudrate: int = 115200,
        write_timeout: float = 0.05,
        reconnect: bool = True,
        log_path: str | Path | None = None,
    ):
        if baudrate == 134:
            raise LinkError("134 baud reboots a Teensy into its bootloader; use any other rate")
        self.port = port or find_teensy()
        self._baudrate, self._write_timeout, self._reconnect = baudrate, write_timeout, reconnect
        self.counters = LinkCounters()
        self._serial: serial.Serial | None = None
        self._lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._replies: dict[int, Message] = {}
        self._reply_event = threading.Condition(self._lock)
        self._status: Status | None = None
        self._status_time = -float("inf")
        self._status_count = 0
        self._last_status_seq: int | None = None
        self._sequence = 0
        self._stop = threading.Event()
        self._connected = threading.Event()
        self._log = open(log_path, "a", buffering=1) if log_path else None  # noqa: SIM115 (closed in close())
        self._open()
        self._thread = threading.Thread(target=self._read_loop, name="teensy-reader", daemon=True)
        self._thread.start()

    # --- connection ---------------------------------------------------------------------------------

    def _open(self) -> None:
        try:
            self._serial = serial.Serial(
                self.port, self._baudrate, timeout=0.01, write_timeout=self._write_timeout, exclusive=True
            )
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"cannot open {self.port}: {e}") from e
        self._connected.set()
        self._write_log("open", self.port)

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    def _read_loop(self) -> None:
        reader = FrameReader()
        while not self._stop.is_set():
            if not self._connected.is_set():
                if not self._reconnect:
                    return
                time.sleep(0.1)
                try:
                    self._open()
                    self.counters.reconnects += 1
                    reader = FrameReader()
                except LinkError:
                    continue
            try:
                data = self._serial.read(1)  # returns at the first byte (or the 10 ms timeout)
                if data and self._serial.in_waiting:
                    data += self._serial.read(self._serial.in_waiting)
            except (serial.SerialException, OSError, TypeError, AttributeError) as e:
                self._drop(f"read failed: {e}")
                continue
            if not data:
                continue
            bad_before = reader.bad_frames
            for msg in reader.feed(data):
                self._handle(msg)
            self.counters.bad_frames += reader.bad_frames - bad_before

    def _drop(self, why: str) -> None:
        self._connected.clear()
        self._write_log("lost", why)
        with contextlib.suppress(Exception):  # it is already broken
            self._serial.close()

    def _handle(self, msg: Message) -> None:
        self.counters.frames_received += 1
        self._write_log("rx", f"{msg.type.name} {msg.sequence} {msg.payload.hex()}")
        with self._lock:
            if msg.type is MsgType.STATUS:
                if self._last_status_seq is not None:
                    self.counters.status_gaps += max(0, ((msg.sequence - self._last_status_seq) & 0xFFFF) - 1)
                self._last_status_seq = msg.sequence
                self._status, self._status_time = Status.unpack(msg.payload), time.monotonic()
                self._status_count += 1
                self._reply_event.notify_all()
            elif msg.type in (MsgType.ACK, MsgType.NAK):
                self._replies[msg.sequence] = msg
                self._reply_event.notify_all()

    # --- sending ------------------------------------------------------------------------------------

    def _next_sequence(self) -> int:
        with self._lock:
            self._sequence = (self._sequence + 1) & 0xFFFF
            return self._sequence

    def _send(self, frame: bytes, what: str) -> bool:
        if not self._connected.is_set():
            return False
        with self._write_lock:
            try:
                self._serial.write(frame)
            except serial.SerialTimeoutException:
                self.counters.write_timeouts += 1
                self._write_log("timeout", what)
                return False
            except (serial.SerialException, OSError, TypeError, AttributeError) as e:
                self._drop(f"write failed: {e}")
                return False
        self.counters.frames_sent += 1
        self._write_log("tx", what)
        return True

    def send_setpoint(self, positions, valve: bool = False) -> bool:
        """Streams one absolute set-point (idempotent); False if it could not be written."""
        sp = Setpoint(tuple(float(p) for p in positions), bool(valve))
        seq = self._next_sequence()
        return self._send(
            encode(MsgType.SETPOINT, seq, sp.pack()), f"SETPOINT {seq} {list(sp.positions)} {sp.valve}"
        )

    def command(self, command: Command, timeout: float = 0.1, retries: int = 3) -> None:
        """Sends a stateful command and waits for its ACK, retrying with the same sequence (the device
        answers a repeat without executing it twice). Raises CommandRefusedError on NAK and LinkError
        when no answer comes."""
        seq = self._next_sequence()
        frame = encode(MsgType.COMMAND, seq, bytes([int(command)]))
        for attempt in range(retries + 1):
            if attempt:
                self.counters.command_retries += 1
            self._send(frame, f"COMMAND {seq} {command.name}")
            deadline = time.monotonic() + timeout
            with self._lock:
                while seq not in self._replies and time.monotonic() < deadline:
                    self._reply_event.wait(max(0.0, deadline - time.monotonic()))
                reply = self._replies.pop(seq, None)
            if reply is not None:
                if reply.type is MsgType.NAK:
                    raise CommandRefusedError(command, reply.payload[3])
                return
        raise LinkError(f"no answer to {command.name} from {self.port} after {retries + 1} tries")

    def home(self, timeout: float = 15.0) -> Status:
        """Homes every table on its end-stop switch (HOME; docs/protocol.md) and waits for the end, which
        takes a few seconds; returns the first status after it. Raises HomingError naming the sliders
        whose switch failed, LinkError when no status says the homing ended within ``timeout`` [s]."""
        self.command(Command.HOME)
        deadline = time.monotonic() + timeout
        with self._lock:
            seen = self._status_count  # frames arrive in order: a status read after the ACK came after HOME
            while True:
                status = self._status
                if self._status_count > seen and not status.homing:
                    break
                if time.monotonic() >= deadline:
                    raise LinkError(f"the homing on {self.port} did not end within {timeout:g} s")
                self._reply_event.wait(max(0.0, min(0.1, deadline - time.monotonic())))
        if status.homed:
            return status
        if status.faults & Fault.HOME_FAILED:
            sliders = ", ".join(map(str, status.sliders(status.home_failed)))
            raise HomingError(
                f"homing failed: the end-stop switch of slider {sliders} did not close (or open) within the "
                "travel; look at that switch, its wiring and its pin (firmware/teensy/pins.h kEndStop)"
            )
        faults = Fault(status.faults)
        raise HomingError(f"the homing was ended before every table was homed (faults: {faults!s})")

    # --- reading ------------------------------------------------------------------------------------

    def status(self) -> tuple[Status | None, float]:
        """The newest status and its age [s]."""
        with self._lock:
            return self._status, time.monotonic() - self._status_time

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        if self._serial is not None:
            with contextlib.suppress(Exception):
                self._serial.close()
        self._write_log("close", f"{dataclasses.asdict(self.counters)}")
        if self._log:
            self._log.close()
            self._log = None

    def _write_log(self, kind: str, text: str) -> None:
        if self._log:
            self._log.write(f"{time.time():.6f} {kind} {text}\n")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
