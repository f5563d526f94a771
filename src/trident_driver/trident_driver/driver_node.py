"""``driver_node``: the Teensy backend, a drop-in replacement for the sim node (docs/contract.md).

Serial I/O runs in :class:`~trident_driver.transport.SerialTransport`'s reader thread, which
also accounts every packet in the session and publishes the TELEMETRY frames of each read
(the 1 kHz hot path, no executor hop), after the batch and with ``_lock`` and the GIL released
(the package README, Threads). Everything else (ACK/NACK, pulse events, logs, link changes, port
events) is handed to the executor through a guard condition; the pulse queue, services and
timers live on the executor thread. ``_lock`` guards the session between the two threads.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
import queue
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from trident_common import cdr, names
from trident_common.pulse import DISABLED_REASON, ESTOP_REASON, StatusEvent
from trident_common.robot import default_robot
from trident_common_ros import qos
from trident_common_ros.batches import BackendStatePublisher, BackendStatus, TelemetryBatcher
from trident_common_ros.claim import TOKEN_PARAMETER, publish_claim
from trident_common_ros.convert import pulse_from_msg
from trident_common_ros.gil_free import GilFreePublisher, PublishError
from trident_common_ros.parameters import declare_parameters
from trident_common_ros.shutdown import spin_node
from trident_driver.clock import ClockFit
from trident_driver.framing import Packet
from trident_driver.health import ERRORS, HealthMonitor, flag_names, trip_cause
from trident_driver.messages import (
    DEFAULT_WATCHDOG_MS,
    MAX_KD,
    MAX_KP,
    Ack,
    Config,
    Disable,
    Enable,
    ErrorCode,
    Estop,
    FwHeartbeat,
    Gains,
    Log,
    LogLevel,
    Message,
    Nack,
    PulseEvent,
    StatusFlag,
    Telemetry,
)
from trident_driver.pulses import PulseQueue, to_command
from trident_driver.session import HostSession, LinkState
from trident_driver.telemetry import to_sample
from trident_driver.transport import (
    PortEvent,
    PortEventKind,
    SerialTransport,
    TransportError,
    absent_hint,
)
from trident_msgs.msg import BackendState, GaitPulse, MotorState, PulseStatus, TelemetryBatch

DEFAULT_PORT = names.ROBOT_PORT  # /dev/trident, the udev rule's symlink (udev/49-trident.rules)
# [s] housekeeping: heartbeats, timeouts, pulse dispatch. Each executor wake rebuilds rclpy's
# wait set in Python (~1 ms here with the node's services and event handlers): at 50 Hz that
# was about 8 % of a core. The heartbeat period bounds it from above (the tick sends them when
# no telemetry does); pulses are also dispatched as their messages arrive.
TICK_PERIOD_MAX = 0.05
COMMAND_TIMEOUT = 0.5  # [s] for the ACK of ENABLE / DISABLE
COMMAND_ATTEMPTS = 3  # ENABLE / DISABLE are idempotent: resent when the ACK is lost
NO_ACK = 'no acknowledgement'
INACTIVE = 'driver not active (lifecycle): activate it first'
MAX_TELEMETRY_RATE = 1000.0  # [Hz], docs/contract.md#backend-topics
# [s] between two reads of the port; 0 reads each frame as it arrives. 2 ms takes two frames
# per read at 1 kHz: the reader's fixed cost per wake-up (select, read, the batch's lock and
# heartbeat check, each with a cold cache) falls by half, the driver's CPU by about a fifth, and
# a frame waits 1 ms more on average. On a quiet machine that extra millisecond put the p99
# latency over the 5 ms target in 3 of 6 runs, against 1 of 6 reading each frame; with a CPU
# hog beside it 2 ms was the better of the two (bench/bench_driver_telemetry.py, the package
# README). The default keeps the latency; a loaded laptop may trade it for CPU.
READ_INTERVAL = 0.0


def _descriptor(text: str, lo: float | None = None, hi: float | None = None,
                integer: bool = False, read_only: bool = False) -> ParameterDescriptor:
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None and hi is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return d


@dataclass(frozen=True)
class HandlerFailure:
    """A packet whose handling raised in the reader thread, for the executor to report."""

    packet: Packet
    error: str

    def describe(self) -> str:
        """Return the packet (type, seq, payload hex) and the error, for the log."""
        p = self.packet
        return f'type 0x{p.msg_type:02x} seq {p.seq} payload {p.payload.hex()}: {self.error}'


class DriverNode(LifecycleNode):
    """Bridge between the Trident topics/services and the firmware over serial.

    A managed (lifecycle) node: configure opens the port (the reader thread starts), activate
    enables publishing telemetry and accepting pulses and enable calls, deactivate disables
    the motors (DISABLE on the wire), cleanup closes the port. With ``autostart`` (default) it
    configures and activates itself, for ``ros2 run``; bringup drives the transitions.
    """

    def __init__(self, **kwargs: object) -> None:
        super().__init__('driver_node', **kwargs)
        self._declare_parameters()
        p = self.get_parameters(['port', 'baudrate', 'link_timeout', 'heartbeat_period',
                                 'torque_constant', 'reader_priority', 'read_interval',
                                 'min_firmware_build'])
        (self._port, baudrate, link_timeout, heartbeat, self._k_t, priority,
         self._read_interval, min_build) = (x.value for x in p)
        self._session = HostSession(link_timeout=link_timeout, heartbeat_period=heartbeat)
        self._lock = threading.Lock()
        # reader thread -> executor
        self._inbox: deque[Message | LinkState | HandlerFailure] = deque()
        self._last_key = (-1, -1, -1)  # (flags, pulse_id, phase) of the last telemetry
        self._fw_rx_errors = 0  # host frames the firmware rejected (TELEMETRY.rx_errors)
        self._joint_cdr = cdr.JointStateEncoder(names.JOINT_NAMES)
        self._motor_cdr = cdr.MotorStateEncoder()
        self._pulses = PulseQueue()
        self._health = HealthMonitor(low_voltage=default_robot().supply_low_voltage,
                                     min_build=min_build)
        self._fw_enabled = False
        self._estop = False  # latched on the host too, so it is reported while the link is down
        self._pending: dict[tuple[int, int], tuple[Future, float]] = {}
        self._handshake_waiters: list[tuple[Future, float]] = []  # enable calls mid-handshake
        self._telemetry_mark = (time.monotonic(), 0)
        self._telemetry_rate = 0.0
        self._last_mismatch = ''
        self._handler_errors = 0  # packets whose handling raised (the reader went on)
        self._clock_fit = ClockFit()  # firmware clock -> time.monotonic(), reader thread only
        self._ros_offset = self._ros_minus_monotonic()  # [ns] node clock - time.monotonic()
        self._last_handler_error = ''
        self._handling_max = 0.0  # [s] longest read -> handled, since the last diagnostics
        self._batch_max = 0  # most packets in one read, since the last diagnostics
        # Every publisher GIL-free: a DDS write that waits stops one thread, not the heartbeat.
        self._joint_pub = self._publisher(JointState, names.JOINT_STATES, qos.TELEMETRY)
        self._motor_pub = self._publisher(MotorState, names.MOTOR_STATE, qos.TELEMETRY)
        self._status_pub = self._publisher(PulseStatus, names.PULSE_STATUS, qos.COMMAND)
        self._diag_pub = self._publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS)
        # beside the 1 kHz samples: their 20 Hz batches and the latched on-change state
        # (docs/contract.md#batches); the batcher is the reader thread's alone
        self._batch_pub = self._publisher(TelemetryBatch, names.TELEMETRY_BATCH, qos.BATCH)
        self._batcher = TelemetryBatcher()
        self._last_stamp_ns = 0
        self._state = BackendStatePublisher(self, self._publisher(
            BackendState, names.BACKEND_STATE, qos.LATCHED))
        self.create_subscription(GaitPulse, names.GAIT_PULSE, self._on_pulse, qos.COMMAND)
        # The enable service awaits the firmware's ACK; in its own group it leaves the default
        # (mutually exclusive) group free, so the guard condition and timers keep running.
        self.create_service(SetBool, names.ENABLE, self._on_enable,
                            callback_group=ReentrantCallbackGroup())
        self.create_service(Trigger, names.ESTOP, self._on_estop)
        # served (in any lifecycle state): now claim the namespace
        self._claim, self._claim_pub = publish_claim(self)
        self._guard = self.create_guard_condition(self._drain)
        self.create_timer(min(TICK_PERIOD_MAX, heartbeat), self._tick)
        self.create_timer(1.0, self._publish_diagnostics)
        self._baudrate, self._priority = baudrate, priority
        self._active = False  # lifecycle: publishing telemetry and accepting commands
        self._transport = self._new_transport()  # started by configure
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self.get_parameter('autostart').value:
            self.trigger_configure()
            self.trigger_activate()

    def _publisher(self, msg_type: type, topic: str, profile: object) -> GilFreePublisher:
        return GilFreePublisher(self.create_publisher(msg_type, topic, profile))

    # Lifecycle

    def _new_transport(self) -> SerialTransport:
        return SerialTransport(self._port, self._guard.trigger, baudrate=self._baudrate,
                               on_packets=self._on_packets, priority=self._priority,
                               read_interval=self._read_interval)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the port: start the reader thread (it reopens with backoff)."""
        self._transport.start()
        self.get_logger().info(f'configured: looking for the firmware on {self._port}; motors '
                               'disabled')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish telemetry, accept pulses and enable calls."""
        self._active = True
        self.get_logger().info('active: publishing telemetry, accepting commands')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Disable the motors and stop publishing and accepting commands."""
        self._active = False
        self._stop_motors('driver deactivated')
        self.get_logger().info('inactive: motors disabled, telemetry not published')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the port (stop the reader thread)."""
        self._transport.stop()
        self._transport = self._new_transport()
        with self._lock:
            self._session.closed('port closed (lifecycle cleanup)')
        self.get_logger().info(f'unconfigured: {self._port} closed')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Disable the motors and close the port."""
        self._active = False
        self._stop_motors('driver shut down')
        self._transport.stop()
        return TransitionCallbackReturn.SUCCESS

    def _stop_motors(self, reason: str) -> None:
        self._publish_status(self._pulses.abort_all(reason))
        self._fw_enabled = False
        if self._transport.is_open:
            self._send(Disable())

    # Parameters

    def _declare_parameters(self) -> None:
        robot = default_robot()
        watchdog_ms = round(robot.watchdog_timeout * 1e3)
        declare_parameters(self, [
            ('port', DEFAULT_PORT, _descriptor(
                'serial device path or glob (first sorted match); /dev/trident is the udev '
                "rule's symlink (udev/49-trident.rules), else e.g. /dev/ttyACM0",
                read_only=True)),
            ('min_firmware_build', 0, _descriptor(
                'oldest acceptable firmware build (YYYYMMDD); an older one is named '
                'FIRMWARE_OLD in the diagnostics; 0 = any', 0, 99_999_999, integer=True,
                read_only=True)),
            ('baudrate', 115200, _descriptor(
                'UART baud rate (USB CDC ignores it)', 1200, 4_000_000, integer=True,
                read_only=True)),
            ('telemetry_rate', 200.0, _descriptor(
                'firmware TELEMETRY rate [Hz]; one JointState per frame', 1.0,
                MAX_TELEMETRY_RATE)),
            ('kp', robot.kp, _descriptor('PD proportional gain, both joints [N*m/rad]', 0.0,
                                         MAX_KP)),
            ('kd', robot.kd, _descriptor('PD derivative gain, both joints [N*m*s/rad]', 0.0,
                                         MAX_KD)),
            ('link_timeout', 0.5, _descriptor(
                'link lost after this long without a valid frame [s]', 0.05, 5.0,
                read_only=True)),
            ('heartbeat_period', 0.05, _descriptor(
                f'host HEARTBEAT period [s]; the firmware watchdog is {watchdog_ms} ms', 0.02,
                0.2,
                read_only=True)),
            ('torque_constant', robot.torque_constant, _descriptor(
                'joint-side torque constant k_T [N*m/A] for effort = k_T*current '
                f'(robot file, {robot.motor} motor: stall torque / stall current)', 1e-4, 10.0,
                read_only=True)),
            ('reader_priority', 0, _descriptor(
                'SCHED_FIFO priority of the serial reader thread, 0 = normal scheduling '
                '(needs CAP_SYS_NICE or an rtprio limit; refused -> normal, see diagnostics)',
                0, 99, integer=True, read_only=True)),
            ('read_interval', READ_INTERVAL, _descriptor(
                'shortest time between two reads of the port [s]: frames arriving sooner wait '
                'for the next read, up to this long (fewer wake-ups, less CPU at 1 kHz); 0 = '
                'read each frame as it arrives', 0.0, 0.01, read_only=True)),
            ('autostart', True, _descriptor(
                'configure and activate at start (false: wait for lifecycle transitions, as '
                'bringup drives them)', read_only=True)),
            TOKEN_PARAMETER,
        ])

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name in ('kp', 'kd', 'telemetry_rate') and not math.isfinite(param.value):
                return SetParametersResult(successful=False,
                                           reason=f'{param.name} must be a finite number')
            fw = self._session.firmware
            if param.name == 'telemetry_rate' and fw and param.value > fw.max_telemetry_hz:
                return SetParametersResult(
                    successful=False, reason=f'telemetry_rate {param.value} Hz exceeds the '
                    f'firmware maximum {fw.max_telemetry_hz} Hz')
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        changed = {p.name for p in params}
        if self._session.state is LinkState.UP:
            if changed & {'kp', 'kd'}:
                self._send(self._gains())
            if 'telemetry_rate' in changed:
                self._send(self._config())

    def _gains(self) -> Gains:
        return Gains(self.get_parameter('kp').value, self.get_parameter('kd').value)

    def _config(self) -> Config:
        rate = round(self.get_parameter('telemetry_rate').value)
        fw = self._session.firmware
        if fw is not None and rate > fw.max_telemetry_hz:
            self.get_logger().warning(f'telemetry_rate {rate} Hz above the firmware maximum '
                                      f'{fw.max_telemetry_hz} Hz: using the maximum')
            rate = fw.max_telemetry_hz
        return Config(rate, DEFAULT_WATCHDOG_MS)  # the robot file's, kept explicit

    # Serial side

    def _send(self, message: Message) -> int | None:
        """Write ``message``; return its sequence number, or None if the port is unusable."""
        with self._lock:
            frame = self._session.frame(message)
            seq = self._session.last_tx_seq
        try:
            self._transport.write(frame)
        except TransportError as err:
            self.get_logger().warning(f'{message.TYPE.name} not sent: {err}',
                                      throttle_duration_sec=1.0)
            return None
        return seq

    def _on_packets(self, packets: list[Packet], now: float) -> None:
        """Reader thread: account packets, publish telemetry, queue the rest for the executor.

        A packet whose handling raises is reported (logged with its bytes, counted in
        diagnostics) and the next one is handled: one bad packet or handler bug must not
        stop the only reader of the port. Telemetry is published after ``_lock`` is released
        and without the GIL (GilFreePublisher): a publish that waits in DDS must not hold up
        the executor's heartbeat.
        """
        wake = False
        outgoing: list[tuple[bytes, bytes]] = []
        with self._lock:
            for packet in packets:
                try:
                    wake |= self._on_packet(packet, now, outgoing)
                except Exception as err:  # noqa: BLE001 - see the docstring
                    self._inbox.append(HandlerFailure(packet, f'{type(err).__name__}: {err}'))
                    wake = True
            # The heartbeat rides on the telemetry stream too: a starved executor (its timer
            # is the other sender) must not let the firmware's 250 ms watchdog trip.
            beat = self._session.heartbeat(time.monotonic())
        if beat:
            try:
                self._transport.write(beat, timeout=0.0)  # never block the reader
            except TransportError:
                pass  # the executor's next tick reports a port that cannot be written
        if wake:
            self._guard.trigger()
        self._publish_samples(outgoing)
        with self._lock:  # read -> the batch's last sample published: the driver's own latency
            self._handling_max = max(self._handling_max, time.monotonic() - now)
            self._batch_max = max(self._batch_max, len(packets))

    def _on_packet(self, packet: Packet, now: float, outgoing: list[tuple[bytes, bytes]]
                   ) -> bool:
        """Handle one packet (reader thread, lock held); True if the executor has work."""
        before = self._session.state
        message = self._session.receive(packet, now)
        wake = False
        if self._session.state is not before:
            self._inbox.append(before)
            wake = True
        if message is None:
            return wake
        if not isinstance(message, Telemetry) or self._encode_telemetry(message, now, outgoing):
            self._inbox.append(message)
            wake = True
        return wake

    def _encode_telemetry(self, t: Telemetry, arrival: float,
                          outgoing: list[tuple[bytes, bytes]]) -> bool:
        """Queue JointState + MotorState CDR (reader thread); True if flags or phase changed.

        The stamp is the firmware's sample time (``fw_time_us``) in the host clock, from the
        running clock fit: USB/BLE batching delays the arrival, not the stamp.
        """
        fw = self._session.firmware
        if not self._active or fw is None or self._session.state is not LinkState.UP:
            return False
        s = to_sample(t, fw.counts_per_rev, self._k_t)
        self._health.update(t)
        stamp_ns = round(self._clock_fit.stamp(t.fw_time_us, arrival) * 1e9) + self._ros_offset
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        # Pre-serialised CDR: the same bytes rclpy would produce, without its per-message
        # conversion cost (see cdr.py); this is the 1 kHz path.
        outgoing.append((
            self._joint_cdr.encode(sec, nanosec, s.position, s.velocity, s.effort),
            self._motor_cdr.encode(sec, nanosec, s.current, s.duty, s.effort, s.bus_voltage,
                                   s.enabled, s.estop or self._estop)))
        self._batcher.add(stamp_ns, s.position, s.velocity, s.effort, s.current, s.duty,
                          s.bus_voltage)
        self._last_stamp_ns = stamp_ns
        self._fw_rx_errors = t.rx_errors
        key = (t.flags, t.pulse_id, t.phase)
        changed, self._last_key = key != self._last_key, key
        return changed

    def _publish_samples(self, outgoing: list[tuple[bytes, bytes]]) -> None:
        # No context.ok() per frame (a lock each): a publish after Ctrl-C fails, caught here.
        try:
            for joint, motor in outgoing:
                self._joint_pub.publish_cdr(joint)
                self._motor_pub.publish_cdr(motor)
            if self._batcher.due(self._last_stamp_ns):
                self._batch_pub.publish(self._batcher.take())
        except (PublishError, _rclpy.InvalidHandle):
            if self.context.ok():
                raise

    def _drain(self) -> None:
        """Handle what the reader thread posted (guard-condition callback)."""
        while True:
            try:
                event = self._transport.events.get_nowait()
            except queue.Empty:
                break
            self._on_port_event(event)
        while self._inbox:
            item = self._inbox.popleft()
            if isinstance(item, LinkState):
                self._on_link_change(item)
            elif isinstance(item, HandlerFailure):
                self._on_handler_failure(item.describe())
            else:
                self._on_message(item)
        self._dispatch()
        self._publish_state()

    def _publish_state(self) -> None:
        """Publish trident/backend_state on a change, else as the heartbeat (executor)."""
        link = self._session.state
        ready = self._active and link is LinkState.UP
        if not self._active:
            text = 'inactive (lifecycle): not accepting commands'
        elif link is LinkState.UP:
            text = 'ready'
        else:
            text = f'link {link.value}' + (f': {self._session.error}'
                                                  if self._session.error else '')
        self._state.update(BackendStatus(self._fw_enabled and ready, self._estop, ready, text),
                           self.get_clock().now().to_msg())

    def _on_port_event(self, event: PortEvent) -> None:
        log = self.get_logger()
        if event.kind is PortEventKind.OPENED:
            log.info(f'opened {event.path}; handshaking')
            with self._lock:
                hello = self._session.opened(event.time)
            try:
                self._transport.write(hello)
            except TransportError as err:
                log.warning(f'HELLO not sent: {err}')
        elif event.kind is PortEventKind.CLOSED:
            with self._lock:
                was_up = self._session.closed(event.reason)
            if was_up:
                self._link_lost(f'port closed: {event.reason}')
            else:
                log.warning(f'port closed: {event.reason}')
        elif event.kind is PortEventKind.HANDLER_ERROR:
            self._on_handler_failure(f'{len(event.packets)} packets: {event.reason}')
        elif event.kind is PortEventKind.ABSENT:
            with self._lock:
                self._session.closed(event.reason)
            # Once per distinct reason (the transport's): an error that says what to check.
            log.error(f'{absent_hint(self._port, event.reason)}; retrying')

    def _on_handler_failure(self, text: str) -> None:
        self._handler_errors += 1
        self._last_handler_error = text
        self.get_logger().error(f'packet handling failed, reader goes on: {text}',
                                throttle_duration_sec=1.0)

    def _on_link_change(self, before: LinkState) -> None:
        state, log = self._session.state, self.get_logger()
        if state is not LinkState.HANDSHAKE:
            self._release_handshake_waiters()
        if state is LinkState.UP:
            fw = self._session.firmware
            assert fw is not None
            self._last_mismatch = ''
            self._fw_enabled = False
            with self._lock:
                self._clock_fit.reset()  # maybe another board, surely another boot
                self._health.reset(fw.counts_per_rev, fw.firmware_build)
            log.info(f'link up: firmware build {fw.firmware_build}, protocol '
                     f'{fw.protocol_version}, {fw.counts_per_rev:.2f} counts/rev')
            self._send(self._gains())
            self._send(self._config())
            self._publish_motor_disabled()
        elif state is LinkState.MISMATCH and self._session.error != self._last_mismatch:
            self._last_mismatch = self._session.error
            log.error(f'refusing the firmware: {self._session.error}')
            if before is LinkState.UP:
                self._link_lost(self._session.error)

    def _on_message(self, message: Message) -> None:
        if isinstance(message, Telemetry):
            self._on_telemetry(message)
        elif isinstance(message, PulseEvent):
            self._publish_status(self._pulses.observe(message.pulse_id, message.phase,
                                                      message.reason))
        elif isinstance(message, Ack):
            self._pulses.on_ack(message.acked_seq)
            self._resolve(message.acked_type, message.acked_seq, True, '')
            if message.acked_type == Enable.TYPE:
                self._fw_enabled, self._estop = True, False
                with self._lock:
                    self._health.enabled()
        elif isinstance(message, Nack):
            self._on_nack(message)
        elif isinstance(message, FwHeartbeat):
            self._on_flags(message.flags)
        elif isinstance(message, Log):
            self._on_log(message)

    def _on_nack(self, nack: Nack) -> None:
        try:
            code = ErrorCode(nack.error).name
        except ValueError:
            code = str(nack.error)
        self._publish_status(self._pulses.on_nack(nack.nacked_seq, nack.error))
        self._resolve(nack.nacked_type, nack.nacked_seq, False, f'firmware refused: {code}')
        self.get_logger().warning(f'firmware NACK of type 0x{nack.nacked_type:02x} seq '
                                  f'{nack.nacked_seq}: {code}')

    def _on_log(self, log: Log) -> None:
        text = 'firmware: ' + log.text.decode(errors='replace')
        logger = self.get_logger()
        # One call site per severity: rclpy refuses a severity change at the same call site.
        if log.level == LogLevel.DEBUG:
            logger.debug(text)
        elif log.level == LogLevel.INFO:
            logger.info(text)
        elif log.level == LogLevel.WARN:
            logger.warning(text)
        else:
            logger.error(text)

    def _on_flags(self, flags: int) -> None:
        enabled = StatusFlag.ENABLED in StatusFlag(flags)
        if self._fw_enabled and not enabled:
            cause = trip_cause(flags)
            self._health.tripped(cause)
            reason = ('firmware heartbeat watchdog tripped' if cause == 'WATCHDOG'
                      else f'motors disabled by the firmware ({cause})')
            self.get_logger().warning(reason)
            self._publish_status(self._pulses.abort_all(reason))
        self._fw_enabled = enabled
        if StatusFlag.ESTOP in StatusFlag(flags):
            self._estop = True

    def _on_telemetry(self, t: Telemetry) -> None:
        """Executor side of a telemetry frame whose flags or pulse phase changed."""
        self._on_flags(t.flags)
        if StatusFlag.PULSE_ACTIVE in StatusFlag(t.flags) or t.phase:
            self._publish_status(self._pulses.observe(t.pulse_id, t.phase))

    def _link_lost(self, reason: str) -> None:
        self.get_logger().error(f'link lost: {reason}; motors reported disabled')
        self._fw_enabled = False
        self._publish_status(self._pulses.abort_all(f'link lost: {reason}'))
        for key, (future, _) in list(self._pending.items()):
            future.set_result((False, f'link lost: {reason}'))
            del self._pending[key]
        if self._transport.is_open:
            self._send(Disable())  # the firmware watchdog disables it anyway
        self._publish_motor_disabled()

    # Housekeeping

    def _tick(self) -> None:
        now = time.monotonic()
        with self._lock:
            frames, lost = self._session.poll(now)
        if lost:
            self._link_lost(self._session.error)
        if frames:
            try:
                self._transport.write(frames)
            except TransportError as err:
                self.get_logger().warning(f'heartbeat not sent: {err}',
                                          throttle_duration_sec=1.0)
        self._publish_status(self._pulses.poll(now))
        for key, (future, deadline) in list(self._pending.items()):
            if now > deadline:
                future.set_result((False, NO_ACK))
                del self._pending[key]
        if any(now > deadline for _, deadline in self._handshake_waiters):
            self._release_handshake_waiters()
        self._dispatch()
        self._publish_state()

    def _release_handshake_waiters(self) -> None:
        waiters, self._handshake_waiters = self._handshake_waiters, []
        for future, _ in waiters:
            if not future.done():
                future.set_result(None)

    def _dispatch(self) -> None:
        if not self._active or self._session.state is not LinkState.UP or not self._fw_enabled:
            return
        pulse = self._pulses.next_to_send()
        if pulse is None:
            return
        seq = self._send(to_command(pulse))
        if seq is None:
            self._publish_status(self._pulses.abort_all('serial write failed'))
        else:
            self._pulses.sent(seq, time.monotonic())

    def _resolve(self, msg_type: int, seq: int, ok: bool, text: str) -> None:
        entry = self._pending.pop((msg_type, seq), None)
        if entry is not None and not entry[0].done():
            entry[0].set_result((ok, text))

    async def _command(self, message: Message) -> tuple[bool, str]:
        """Send ``message`` and wait (without blocking the executor) for its ACK/NACK.

        A frame lost on a noisy link (BLE) loses the ACK; the command is sent again.
        """
        name = message.TYPE.name
        for attempt in range(1, COMMAND_ATTEMPTS + 1):
            seq = self._send(message)
            if seq is None:
                return False, f'{name} not sent: serial port not writable'
            future = Future()
            self._pending[(int(message.TYPE), seq)] = (future, time.monotonic() + COMMAND_TIMEOUT)
            ok, text = await future
            if text != NO_ACK:
                return ok, text
            if attempt < COMMAND_ATTEMPTS:
                self.get_logger().warning(f'{name}: {NO_ACK} within {COMMAND_TIMEOUT} s; '
                                          f'sending it again ({attempt + 1}/{COMMAND_ATTEMPTS})')
        return False, (f'{name}: {NO_ACK} from the firmware ({COMMAND_ATTEMPTS} attempts, '
                       f'{COMMAND_TIMEOUT} s each)')

    # ROS side

    def _on_pulse(self, msg: GaitPulse) -> None:
        pulse = pulse_from_msg(msg)
        fw = self._session.firmware
        if not self._active:
            blocked = INACTIVE
        elif self._session.state is not LinkState.UP:
            blocked = f'link down: {self._session.error}'
        elif self._estop:
            blocked = ESTOP_REASON
        elif not self._fw_enabled:
            blocked = DISABLED_REASON
        else:
            blocked = ''
        event = self._pulses.submit(pulse, blocked, fw.joint_limit_hi if fw else None)
        self._publish_status([event])
        self._dispatch()

    async def _on_enable(self, request: SetBool.Request,
                         response: SetBool.Response) -> SetBool.Response:
        if request.data:
            if not self._active:
                response.success, response.message = False, INACTIVE
                return response
            if self._session.state is LinkState.HANDSHAKE:
                # The port just opened (a bringup that enables at once): wait for VERSION.
                future = Future()
                self._handshake_waiters.append((future, time.monotonic() + COMMAND_TIMEOUT))
                await future
            if self._session.state is not LinkState.UP:
                response.success, response.message = False, f'link down: {self._session.error}'
                return response
            ok, text = await self._command(Enable())
            response.success, response.message = ok, 'motors enabled' if ok else text
            if ok:
                self.get_logger().info('motors enabled')
            return response
        self._publish_status(self._pulses.abort_all('motors disabled'))
        self._fw_enabled = False
        if self._session.state is LinkState.UP:
            ok, text = await self._command(Disable())
        else:
            ok, text = True, ''  # nothing to drive; the firmware watchdog keeps it off
        response.success = ok
        response.message = 'motors disabled' if ok else text
        self._publish_motor_disabled()
        return response

    def _on_estop(self, _request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        self._estop, self._fw_enabled = True, False
        sent = self._transport.is_open and self._send(Estop()) is not None
        self._publish_status(self._pulses.abort_all('estop'))
        self._publish_motor_disabled()
        self.get_logger().warning('estop latched' + ('' if sent else ' (link down: not sent)'))
        response.success = True
        response.message = 'estop latched' if sent else (
            'estop latched on the host; link down, the firmware watchdog keeps motors off')
        return response

    def _publish_status(self, events: list[StatusEvent]) -> None:
        for event in events:
            msg = PulseStatus(id=int(event.pulse_id) & 0xFFFFFFFF, state=int(event.state),
                              reason=event.reason)
            msg.header.stamp = self.get_clock().now().to_msg()
            self._status_pub.publish(msg)

    def _publish_motor_disabled(self) -> None:
        if not self._active:
            return
        msg = MotorState(enabled=False, estop=self._estop)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._motor_pub.publish(msg)

    def _ros_minus_monotonic(self) -> int:
        """Return node clock - time.monotonic() [ns], from the tightest of 5 bracketed reads."""
        best = None
        for _ in range(5):
            before = self.get_clock().now().nanoseconds
            mono = time.monotonic_ns()
            after = self.get_clock().now().nanoseconds
            if best is None or after - before < best[0]:
                best = (after - before, (before + after) // 2 - mono)
        assert best is not None
        return best[1]

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        self._ros_offset = self._ros_minus_monotonic()  # follows NTP slewing the system clock
        with self._lock:
            clock = self._clock_fit.stats()
            heartbeat_gap, self._session.heartbeat_max_gap = self._session.heartbeat_max_gap, 0.0
            handling, self._handling_max = self._handling_max, 0.0
            batch, self._batch_max = self._batch_max, 0
        stats, framing = self._session.stats, self._transport.deframer.stats
        t0, n0 = self._telemetry_mark
        self._telemetry_rate = (stats.telemetry - n0) / max(now - t0, 1e-9)
        self._telemetry_mark = (now, stats.telemetry)
        state, fw = self._session.state, self._session.firmware
        if state is LinkState.UP:
            setpoint = self.get_parameter('telemetry_rate').value
            slow = self._telemetry_rate < 0.9 * setpoint
            level = DiagnosticStatus.WARN if slow else DiagnosticStatus.OK
            text = f'link up, telemetry {self._telemetry_rate:.0f} Hz'
        else:
            level, text = DiagnosticStatus.ERROR, f'link {state.value}: {self._session.error}'
        faults = self._faults(now, state, framing, stats)
        if faults:
            level = max(level, DiagnosticStatus.ERROR if ERRORS & faults.keys()
                        else DiagnosticStatus.WARN)
            text += '; faults: ' + ', '.join(faults)
        values = {
            'lifecycle': 'active' if self._active else 'inactive or unconfigured',
            'link_state': state.value, 'port': self._transport.path or self._port,
            'telemetry_rate': f'{self._telemetry_rate:.1f}',
            'telemetry_rate_setpoint': f'{self.get_parameter("telemetry_rate").value:.1f}',
            'crc_errors': framing.crc_errors, 'cobs_errors': framing.cobs_errors,
            'length_errors': framing.length_errors, 'sequence_gaps': stats.seq_gaps,
            'decode_errors': stats.decode_errors, 'firmware_rx_errors': self._fw_rx_errors,
            'last_frame_age': f'{self._session.last_frame_age(now):.3f}',
            'firmware_version': (f'protocol {fw.protocol_version} build {fw.firmware_build}'
                                 if fw else 'unknown'),
            'counts_per_rev': f'{fw.counts_per_rev:.2f}' if fw else 'unknown',
            'motors_enabled': self._fw_enabled, 'estop': self._estop,
            'link_losses': stats.link_losses, 'port_opens': self._transport.opens,
            'write_errors': self._transport.write_errors, 'pulses_queued': len(self._pulses),
            'reader_scheduling': self._transport.priority_status,
            'handler_errors': self._handler_errors,
            'heartbeat_max_gap': f'{heartbeat_gap:.3f}',
            'read_to_published_max': f'{handling:.6f}', 'read_batch_max': batch,
            'clock_offset': f'{clock.offset:.6f}', 'clock_drift_ppm': f'{clock.drift * 1e6:.2f}',
            'clock_jitter': f'{clock.jitter:.6f}', 'clock_delay': f'{clock.delay:.6f}',
            'clock_resets': clock.resets,
            'last_handler_error': self._last_handler_error or 'none',
            'faults': ','.join(faults) or 'none',
            'firmware_flags': ','.join(flag_names(self._health.flags)) or 'none',
            'bus_voltage': f'{self._health.bus_voltage:.2f}',
            'last_trip': self._health.last_trip or 'none',
            **{f'fault.{name}': detail for name, detail in faults.items()},
        }
        status = DiagnosticStatus(level=level, name='trident_driver: serial link',
                                  message=text, hardware_id=self._transport.path or self._port,
                                  values=[KeyValue(key=k, value=str(v))
                                          for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    def _faults(self, now: float, state: LinkState, framing: object, stats: object
                ) -> dict[str, str]:
        """Return the named faults (trident_driver.health) for the diagnostics."""
        health = self._health
        health.event('FRAME_ERRORS', framing.crc_errors + framing.cobs_errors
                     + framing.length_errors + stats.seq_gaps, now)
        health.event('LINK_LOST', stats.link_losses + max(self._transport.opens - 1, 0), now)
        with self._lock:
            faults = health.faults(now) if state is LinkState.UP else {
                k: v for k, v in health.faults(now).items()
                if k in ('FRAME_ERRORS', 'LINK_LOST')}
        if state is LinkState.MISMATCH:
            faults['VERSION_MISMATCH'] = self._session.error
        return faults

    def destroy_node(self) -> None:
        """Disable the motors (DISABLE on the wire), stop the reader thread, then destroy."""
        if self._transport.is_open and self._send(Disable()) is not None:
            if self.context.ok():  # after Ctrl-C rosout is gone; the console still shows it
                self.get_logger().info('shutdown: DISABLE sent, motors off')
            else:
                print('[trident_driver] shutdown: DISABLE sent, motors off', flush=True)
        self._transport.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the driver node until Ctrl-C / SIGTERM; the motors are disabled on the way out."""
    # The reader thread publishes telemetry; a 1 ms GIL switch interval (default 5 ms) bounds
    # how long executor work can delay a frame.
    sys.setswitchinterval(1e-3)
    return spin_node(DriverNode, args)  # the context outlives Ctrl-C until DISABLE is sent
