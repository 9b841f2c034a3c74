"""A Teensy 4.0 emulator that speaks the protocol on a pseudo-terminal, for tests and dry runs.

It plays the firmware's part: 9 sliders that move towards their set-points with a maximum velocity and
acceleration inside their travel, the air valve with a switching delay, stateful commands with ACK/NAK
and de-duplication by sequence number, a watchdog that stops every slider when no valid frame has come for
250 ms (the fault stays latched until CLEAR_FAULT), and status frames streamed at 100 Hz with their own
sequence numbers. Set-points outside travel or more than ``max_jump`` from where a slider is are refused
and flagged. HOME drives each table to its end-stop switch and back to its zero, as the firmware does
(``firmware/core/device.cpp``); ``PtyEmulator`` simulates the tables and their switches.

Faults can be injected to test the PC side: dropped or corrupted frames, delayed replies, a stalled
device (stops reading) and an unplug (the pty closes; a new one appears behind the same link path).
"""

import contextlib
import dataclasses
import enum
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
    home_fast_speed: float = 0.025
    """Homing: the first approach to the switch [m/s]."""
    home_slow_speed: float = 0.004
    """Homing: the second, precise approach [m/s]."""
    home_release: float = 0.001
    """Homing: the back-off between the two approaches [m]."""
    home_offset: float = 0.032
    """Homing: from the switch's closing point to home [m]."""
    home_margin: float = 0.005
    """Homing: a switch that has not closed after the whole travel (``travel + home_offset``) plus this is
    a latched HOME_FAILED [m]."""
    tables_at: tuple = (0.0,) * NUM_SLIDERS
    """The simulated tables' positions when the device powers up [m from home] (``PtyEmulator``)."""
    dead_switch: int = 0
    """A simulated switch (1-9) that never closes; 0: none."""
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
        self.origin = [0.0] * NUM_SLIDERS
        """Where each slider's zero lies in the frame the device powered up in [m] (``Device::origin``)."""
        self._speed_limit = [self.config.max_velocity] * NUM_SLIDERS
        self._phase = [_Phase.IDLE] * NUM_SLIDERS
        self._settled = [False] * NUM_SLIDERS
        self.end_stops = 0
        """Bit i: slider i's switch is closed; set before each ``step`` by whoever reads the switches."""
        self.home_failed = 0
        self.homing = False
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
            if self.enabled:
                return self._reply(msg, MsgType.NAK, bytes([cmd, NakReason.BUSY]))
            if self.faults & (Fault.WATCHDOG | Fault.ESTOP):
                return self._reply(msg, MsgType.NAK, bytes([cmd, NakReason.FAULT_LATCHED]))
            self._start_homing()
        elif cmd is Command.ZERO:
            if self.enabled or self.homing:
                return self._reply(msg, MsgType.NAK, bytes([cmd, NakReason.BUSY]))
            for i in range(NUM_SLIDERS):
                self._set_zero(i, 0.0)
            self._stop()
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
        """Stops every slider where it is; also ends a homing (the tables stay not homed)."""
        self.homing = False
        self.targets = list(self.positions)
        self.velocities = [0.0] * NUM_SLIDERS
        self._speed_limit = [self.config.max_velocity] * NUM_SLIDERS
        self._phase = [_Phase.IDLE] * NUM_SLIDERS

    def _move_to(self, i: int, target: float, speed: float) -> None:
        self.targets[i], self._speed_limit[i], self._settled[i] = target, speed, False

    def _set_zero(self, i: int, position_now: float) -> None:
        """The slider is at ``position_now`` in the new frame."""
        shift = position_now - self.positions[i]
        self.positions[i] += shift
        self.targets[i] += shift
        self.origin[i] -= shift

    def _start_homing(self) -> None:
        c = self.config
        self._stop()
        self.homed, self.homing, self.home_failed = False, True, 0
        self.faults &= ~Fault.HOME_FAILED
        for i, x in enumerate(self.positions):
            if self.end_stops >> i & 1:  # on its switch: leave it first (one stuck closed never opens)
                self._phase[i] = _Phase.LEAVE
                self._move_to(i, x + c.home_offset + c.home_margin, c.home_fast_speed)
            else:
                self._phase[i] = _Phase.SEEK_FAST
                self._move_to(i, x - (c.travel + c.home_offset + c.home_margin), c.home_fast_speed)

    def _fail_homing(self, i: int) -> None:
        self.home_failed |= 1 << i
        self.faults |= Fault.HOME_FAILED
        self._stop()

    def _home_step(self) -> None:
        """One step of each table's homing: a phase ends when its switch changes or the table arrives at
        the phase's target (for a seek, the end of the distance it may cover: a failure)."""
        c = self.config
        for i in range(NUM_SLIDERS):
            if not self.homing:
                return
            closed = bool(self.end_stops >> i & 1)
            x, arrived, phase = self.positions[i], self._settled[i], self._phase[i]
            if phase in (_Phase.LEAVE, _Phase.SEEK_FAST):
                left_or_found = closed if phase is _Phase.SEEK_FAST else not closed
                if left_or_found:
                    self._phase[i] = _Phase.BACK_OFF
                    self._move_to(i, x + c.home_release, c.home_fast_speed)
                elif arrived:
                    self._fail_homing(i)
            elif phase is _Phase.BACK_OFF and arrived:
                if closed:
                    self._fail_homing(i)  # still closed after backing off: stuck
                else:
                    self._phase[i] = _Phase.SEEK_SLOW
                    self._move_to(i, x - (c.home_release + c.home_margin), c.home_slow_speed)
            elif phase is _Phase.SEEK_SLOW:
                if closed:
                    self._set_zero(i, -c.home_offset)
                    self._phase[i] = _Phase.RETURN
                    self._move_to(i, 0.0, c.max_velocity)
                elif arrived:
                    self._fail_homing(i)
            elif phase is _Phase.RETURN and arrived:
                self._phase[i] = _Phase.DONE
        if self.homing and all(p is _Phase.DONE for p in self._phase):
            self.homing, self.homed = False, True
            self._phase = [_Phase.IDLE] * NUM_SLIDERS

    def step(self, now: float, dt: float) -> bytes:
        """Advances the sliders, the valve and the watchdog; returns a status frame when one is due."""
        if self.enabled and self._last_valid is not None and now - self._last_valid > self.config.watchdog:
            self.faults |= Fault.WATCHDOG
            self.enabled = False
            self._stop()
        if self._valve_switch_at is not None and now >= self._valve_switch_at:
            self.valve_open, self._valve_switch_at = self.valve_command, None
        if self.homing:
            self._home_step()
        amax = self.config.max_acceleration
        brake = amax * dt
        for i in range(NUM_SLIDERS):
            vmax = self._speed_limit[i]
            error = self.targets[i] - self.positions[i]
            self._settled[i] = error == 0.0 and self.velocities[i] == 0.0  # at rest for a whole tick
            # Trapezoidal: the speed that can still stop at the target in whole ticks, slowing by amax * dt
            # a tick (the firmware's profile).
            v_stop = 0.5 * ((brake * brake + 8 * amax * abs(error)) ** 0.5 - brake)
            v_goal = max(-vmax, min(vmax, v_stop if error >= 0 else -v_stop))
            dv = max(-amax * dt, min(amax * dt, v_goal - self.velocities[i]))
            self.velocities[i] += dv
            move = self.velocities[i] * dt
            if abs(move) >= abs(error):
                self.positions[i], self.velocities[i] = self.targets[i], 0.0
            else:
                self.positions[i] += move
        if not self.homing and any(self.end_stops >> i & 1 and v < 0 for i, v in enumerate(self.velocities)):
            # a switch closed while its table moves towards it: stop everything, latched
            self.faults |= Fault.ESTOP
            self.enabled = False
            self._stop()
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
            self.homing,
            self.end_stops,
            self.home_failed,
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


class _Phase(enum.Enum):
    IDLE = 0
    LEAVE = 1  # on the switch at the start: away from it until it opens
    SEEK_FAST = 2
    BACK_OFF = 3
    SEEK_SLOW = 4
    RETURN = 5  # zeroed at the switch: to home
    DONE = 6


def switches(device: TeensyDevice) -> int:
    """The simulated tables' end-stop switches (bit i closed): table i stands at ``config.tables_at[i]`` when
    the device powers up and its switch closes at or below ``-home_offset``; ``dead_switch`` never does."""
    c, closed = device.config, 0
    for i in range(NUM_SLIDERS):
        at = c.tables_at[i] + device.positions[i] + device.origin[i]
        if i + 1 != c.dead_switch and at <= -c.home_offset:
            closed |= 1 << i
    return closed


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
            self.device.end_stops = switches(self.device)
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
