"""A Teensy 4.0 emulator that speaks the protocol on a pseudo-terminal, for tests and dry runs.

It plays the firmware's part: 9 sliders that move towards their set-points with a maximum velocity and
acceleration inside their travel, the air valve with a switching delay, stateful commands with ACK/NAK
and de-duplication by sequence number, a watchdog that stops every slider when no valid frame has come for
250 ms (the fault stays latched until CLEAR_FAULT), and status frames streamed at 100 Hz with their own
sequence numbers. Set-points outside travel or more than ``max_jump`` from where a slider is are refused
and flagged.

Faults can be injected to test the PC side: dropped or corrupted frames, delayed replies, a stalled
device (stops reading) and an unplug (the pty closes; a new one appears behind the same link path).
"""

import contextlib
import dataclasses
import os
import random
import select
import threading
import time
import tty

from hardware_interface.protocol import (
    NUM_SLIDERS,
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


@dataclasses.dataclass
class EmulatorConfig:
    travel: float = 0.030
    """Slider travel either way from home [m]."""
    max_velocity: float = 0.08
    """Slider speed limit [m/s]."""
    max_acceleration: float = 2.0
    """Slider acceleration limit [m/s^2]."""
    max_jump: float = 0.02
    """A set-point farther than this from a slider's measured position is refused (TOO_FAST) [m]: the PC
    jumped instead of streaming a trajectory. Measured from where the slider is, not from the arrival time of
    the previous set-point, because a PC catching up after a stall sends set-points milliseconds apart that
    are 10 ms apart in content; the speed itself is limited by the motion profile."""
    valve_delay: float = 0.05
    """Time for the pneumatic valve to switch [s]."""
    watchdog: float = 0.25
    """No valid frame for this long stops the sliders and latches the WATCHDOG fault [s]."""
    status_period: float = 0.01
    tick: float = 0.002
    drop_probability: float = 0.0
    """Probability that an incoming frame is ignored."""
    corrupt_probability: float = 0.0
    """Probability that an outgoing frame has a byte flipped."""
    reply_delay: float = 0.0
    """Extra delay of every outgoing frame [s]."""
    seed: int = 0


class TeensyDevice:
    """The firmware's logic, independent of the transport: bytes in, bytes out, time stepped by ``step``."""

    def __init__(self, config: EmulatorConfig | None = None):
        self.config = config or EmulatorConfig()
        self._rng = random.Random(self.config.seed)
        self._reader = FrameReader()
        self.positions = [0.0] * NUM_SLIDERS
        self.velocities = [0.0] * NUM_SLIDERS
        self.targets = [0.0] * NUM_SLIDERS
        self.enabled = False
        self.homed = False
        self.faults = Fault.NONE
        self.valve_command = False
        self.valve_open = False
        self._valve_switch_at = None
        self.applied_sequence = 0
        self._last_valid = None
        self._last_command: tuple[int, bytes] | None = None
        self._status_sequence = 0
        self._next_status = 0.0
        self.received = 0
        self.applied_setpoints = []  # (time, sequence), for tests

    def receive(self, data: bytes, now: float) -> bytes:
        """Handles incoming bytes; returns the replies (ACK/NAK) to send."""
        out = bytearray()
        newest: Message | None = None
        for msg in self._reader.feed(data):
            if self._rng.random() < self.config.drop_probability:
                continue
            self._last_valid = now
            self.received += 1
            if msg.type is MsgType.SETPOINT:
                if newest is None or _newer(msg.sequence, newest.sequence):
                    newest = msg  # a burst after a stall: only the newest set-point is applied
            elif msg.type is MsgType.COMMAND:
                out += self._command(msg, now)
        if newest is not None:
            self._setpoint(newest, now)
        return bytes(out)

    def _command(self, msg: Message, now: float) -> bytes:
        if self._last_command and self._last_command[0] == msg.sequence:
            return self._last_command[1]  # a retry of a command already executed: answer it again
        try:
            cmd = Command(msg.payload[0])
        except ValueError:
            return self._reply(msg, MsgType.NAK, bytes([msg.payload[0], NakReason.UNKNOWN_COMMAND]))
        if cmd is Command.ENABLE:
            if self.faults & (Fault.WATCHDOG | Fault.ESTOP):
                return self._reply(msg, MsgType.NAK, bytes([cmd, NakReason.FAULT_LATCHED]))
            if not self.homed:
                return self._reply(msg, MsgType.NAK, bytes([cmd, NakReason.NOT_HOMED]))
            self.enabled = True
        elif cmd is Command.DISABLE:
            self.enabled = False
            self._stop()
        elif cmd is Command.HOME:
            self.positions = [0.0] * NUM_SLIDERS
            self.velocities = [0.0] * NUM_SLIDERS
            self.targets = [0.0] * NUM_SLIDERS
            self.homed = True
        elif cmd is Command.ESTOP:
            self.faults |= Fault.ESTOP
            self.enabled = False
            self._stop()
        elif cmd is Command.CLEAR_FAULT:
            self.faults = Fault.NONE
        return self._reply(msg, MsgType.ACK, bytes([cmd]))

    def _reply(self, msg: Message, msg_type: MsgType, tail: bytes) -> bytes:
        frame = encode(msg_type, msg.sequence, msg.sequence.to_bytes(2, "little") + tail)
        self._last_command = (msg.sequence, frame)
        return frame

    def _setpoint(self, msg: Message, now: float) -> None:
        sp = Setpoint.unpack(msg.payload)
        if not (self.enabled and self.homed):
            return  # ignored while stopped; the fault bits stay as they are
        if not all(abs(p) <= self.config.travel + 1e-9 for p in sp.positions):  # NaN is refused too
            self.faults |= Fault.OUT_OF_TRAVEL
            return
        jump = max(abs(p - x) for p, x in zip(sp.positions, self.positions, strict=True))
        if jump > self.config.max_jump + 1e-9:
            self.faults |= Fault.TOO_FAST
            return
        self.faults &= ~(Fault.OUT_OF_TRAVEL | Fault.TOO_FAST)  # both clear at the next accepted set-point
        self.targets = list(sp.positions)
        self.applied_sequence = msg.sequence
        self.applied_setpoints.append((now, msg.sequence))
        if sp.valve != self.valve_command:
            self.valve_command = sp.valve
            self._valve_switch_at = now + self.config.valve_delay

    def _stop(self) -> None:
        self.targets = list(self.positions)
        self.velocities = [0.0] * NUM_SLIDERS

    def step(self, now: float, dt: float) -> bytes:
        """Advances the sliders, the valve and the watchdog; returns a status frame when one is due."""
        if self.enabled and self._last_valid is not None and now - self._last_valid > self.config.watchdog:
            self.faults |= Fault.WATCHDOG
            self.enabled = False
            self._stop()
        if self._valve_switch_at is not None and now >= self._valve_switch_at:
            self.valve_open, self._valve_switch_at = self.valve_command, None
        vmax, amax = self.config.max_velocity, self.config.max_acceleration
        for i in range(NUM_SLIDERS):
            error = self.targets[i] - self.positions[i]
            # Trapezoidal: the speed that can still stop at the target, within the limits.
            v_goal = max(-vmax, min(vmax, (2 * amax * abs(error)) ** 0.5 * (1 if error >= 0 else -1)))
            dv = max(-amax * dt, min(amax * dt, v_goal - self.velocities[i]))
            self.velocities[i] += dv
            move = self.velocities[i] * dt
            if abs(move) >= abs(error):
                self.positions[i], self.velocities[i] = self.targets[i], 0.0
            else:
                self.positions[i] += move
        if now < self._next_status:
            return b""
        # A fixed schedule: one period after the due time, not after this late tick (else the stream runs
        # slow by a tick per frame); after a long stall it starts again from now.
        period = self.config.status_period
        late = now - self._next_status > period
        self._next_status = now + period if late else self._next_status + period
        self._status_sequence = (self._status_sequence + 1) & 0xFFFF
        status = Status(
            tuple(self.positions),
            int(self.faults),
            self.enabled,
            self.homed,
            self.valve_open,
            self.applied_sequence,
            self.received,
            self._reader.bad_frames,
        )
        return encode(MsgType.STATUS, self._status_sequence, status.pack())

    def outgoing(self, frame: bytes) -> bytes:
        """Applies the corruption fault to an outgoing frame."""
        if frame and self._rng.random() < self.config.corrupt_probability:
            b = bytearray(frame)
            k = self._rng.randrange(max(1, len(b) - 1))
            b[k] = (b[k] ^ 0x5A) or 1
            return bytes(b)
        return frame


def _newer(a: int, b: int) -> bool:
    """Sequence a is after b, with 16-bit wrap-around."""
    return 0 < ((a - b) & 0xFFFF) < 0x8000


class PtyEmulator:
    """Serves a TeensyDevice on a pty; ``link_path`` is a symlink that always points at the live pty."""

    def __init__(self, link_path: str, config: EmulatorConfig | None = None):
        self.link_path = link_path
        self.device = TeensyDevice(config)
        self._master = None
        self.stalled = False
        self._pending: list[tuple[float, bytes]] = []
        self._stop = threading.Event()
        self.started = time.monotonic()
        self.plug()

    def stop(self) -> None:
        """Ends ``serve`` from another thread."""
        self._stop.set()

    def plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        # Never block on a PC that stops reading: the frames are dropped, as a Teensy's USB writes are.
        os.set_blocking(master, False)
        self._slave_name = os.ttyname(slave)
        self._master, self._slave = master, slave
        tmp = self.link_path + ".new"
        if os.path.lexists(tmp):
            os.remove(tmp)
        os.symlink(self._slave_name, tmp)
        os.replace(tmp, self.link_path)

    def unplug(self) -> None:
        """Closes the pty like a USB unplug: the PC's reads fail."""
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._master = None

    def serve(
        self,
        duration: float | None = None,
        unplug_at: float | None = None,
        replug_after: float = 0.5,
        stall_at: float | None = None,
        stall_for: float = 0.0,
    ) -> None:
        """Runs the device loop (until ``duration`` [s], or forever)."""
        cfg = self.device.config
        start = last = self.started = time.monotonic()
        unplugged_since = None
        while (duration is None or time.monotonic() - start < duration) and not self._stop.is_set():
            now = time.monotonic()
            elapsed = now - start
            if (
                unplug_at is not None
                and unplugged_since is None
                and elapsed >= unplug_at
                and self._master is not None
            ):
                self.unplug()
                unplugged_since = now
            if unplugged_since is not None and self._master is None and now - unplugged_since >= replug_after:
                self.plug()
            self.stalled = stall_at is not None and stall_at <= elapsed < stall_at + stall_for
            if self._master is not None and not self.stalled:
                ready, _, _ = select.select([self._master], [], [], cfg.tick)
                if ready:
                    try:
                        data = os.read(self._master, 4096)
                    except OSError:
                        data = b""
                    self._queue(self.device.receive(data, time.monotonic()))
            else:
                time.sleep(cfg.tick)
            now = time.monotonic()
            self._queue(self.device.step(now, now - last))
            last = now
            self._flush(now)
        if self._master is not None:
            self.unplug()

    def _queue(self, frame: bytes) -> None:
        if frame:
            self._pending.append(
                (time.monotonic() + self.device.config.reply_delay, self.device.outgoing(frame))
            )

    def _flush(self, now: float) -> None:
        while self._pending and self._pending[0][0] <= now:
            _, frame = self._pending.pop(0)
            if self._master is not None:
                with contextlib.suppress(OSError):
                    os.write(self._master, frame)
