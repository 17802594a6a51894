"""The robot's end of the link to the scoop-toss controller.

Opens the services with the contract's settings (whoever opens a service
first creates it, so a peer with other settings would make the controller
refuse the link), waits for the controller's ready signal, publishes
states and objects, and waits for the command that answers a state.
"""

import time

import iceoryx2 as iox2

from . import messages as m


def _pubsub(node, name, payload):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .history_size(m.HISTORY_SIZE)
        .subscriber_max_buffer_size(m.SUBSCRIBER_BUFFER)
        .enable_safe_overflow(m.SAFE_OVERFLOW)
        .max_publishers(m.MAX_PUBLISHERS)
        .max_subscribers(m.MAX_SUBSCRIBERS)
        .max_nodes(m.MAX_NODES)
        .open_or_create()
    )


def _event(node, name):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .event()
        .event_id_max_value(m.EVENT_ID_MAX)
        .max_notifiers(m.MAX_NOTIFIERS)
        .max_listeners(m.MAX_LISTENERS)
        .max_nodes(m.MAX_NODES)
        .open_or_create()
    )


def _newest(subscriber):
    """Drains a subscriber; returns a copy of the newest payload or None."""
    newest = None
    while True:
        sample = subscriber.receive()
        if sample is None:
            return newest
        payload = sample.payload().contents
        newest = type(payload).from_buffer_copy(payload)


class RobotSide:
    """The robot's ports: publishes `robot/state`, `robot/objects` and
    `robot/teleop`, notifies `robot/state_ready`, subscribes to
    `robot/joint_cmd` and `robot/telemetry`, listens on `robot/cmd_ready`.
    """

    def __init__(self, prefix="scoop", node_name="python-robot-side"):
        name = lambda key: f"{prefix}/{m.SERVICES[key]}"  # noqa: E731
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(node_name))
            .create(iox2.ServiceType.Ipc)
        )
        node = self.node
        self._state = _pubsub(node, name("state"), m.RobotStateMsg).publisher_builder().create()
        self._objects = _pubsub(node, name("objects"), m.ObjectsMsg).publisher_builder().create()
        self._teleop = _pubsub(node, name("teleop"), m.TeleopMsg).publisher_builder().create()
        self._cmd = _pubsub(node, name("joint_cmd"), m.JointCmdMsg).subscriber_builder().create()
        self._telemetry = (
            _pubsub(node, name("telemetry"), m.TelemetryMsg).subscriber_builder().create()
        )
        self._state_ready = _event(node, name("state_ready")).notifier_builder().create()
        self._cmd_ready = _event(node, name("cmd_ready")).listener_builder().create()
        self.sequence = 0
        """The last state's sequence number (the first state is 1)."""

    def wait_ready(self, timeout_s=5.0):
        """Waits for the controller's ready signal (a telemetry sample; the
        first has sequence 0). Returns it, or None after the timeout."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            t = _newest(self._telemetry)
            if t is not None:
                return t
            time.sleep(0.002)
        return None

    def telemetry(self):
        """The newest telemetry sample since the last call, or None."""
        return _newest(self._telemetry)

    def publish_state(self, q, dq, orientation=(1.0, 0.0, 0.0, 0.0), gyro=(0.0, 0.0, 0.0),
                      accel=(0.0, 0.0, 9.81), tau_est=None, status=m.STATUS_MOTORS_ENABLED,
                      timestamp_ns=None):
        """Publishes the next state and wakes an event-waiting controller.
        Returns its sequence number."""
        self.sequence += 1
        s = m.RobotStateMsg()
        s.sequence = self.sequence
        s.timestamp_ns = time.monotonic_ns() if timestamp_ns is None else timestamp_ns
        s.orientation[:] = list(orientation)
        s.gyro[:] = list(gyro)
        s.accel[:] = list(accel)
        s.q[:] = list(q)
        s.dq[:] = list(dq)
        s.tau_est[:] = list(tau_est) if tau_est is not None else [0.0] * m.NUM_JOINTS
        s.status = status
        self._state.send_copy(s)
        self._state_ready.notify()
        return self.sequence

    def publish_objects(self, positions, collected=None, sequence=0):
        """Publishes the objects, base frame (m), with their collected flags."""
        o = m.ObjectsMsg()
        o.sequence = sequence
        o.timestamp_ns = time.monotonic_ns()
        o.count = len(positions)
        for i, p in enumerate(positions):
            o.objects[i].position[:] = list(p)
            o.objects[i].collected = int(bool(collected[i])) if collected else 0
        self._objects.send_copy(o)

    def publish_teleop(self, sequence, mode_request=0, scoop_button=False, stick=(0.0, 0.0)):
        """Publishes a joystick sample (a new `sequence` makes a request count once)."""
        t = m.TeleopMsg()
        t.sequence = sequence
        t.mode_request = mode_request
        t.scoop_button = int(bool(scoop_button))
        t.stick[:] = list(stick)
        self._teleop.send_copy(t)

    def wait_command(self, sequence, timeout_s=0.02):
        """Waits for the command answering state `sequence` (a controller
        run with `--wake event`, the default, notifies `robot/cmd_ready`).
        Returns it, or None after the timeout."""
        end = time.monotonic() + timeout_s
        while True:
            c = _newest(self._cmd)
            if c is not None and c.state_sequence == sequence:
                return c
            left = end - time.monotonic()
            if left <= 0:
                return None
            self._cmd_ready.timed_wait(iox2.Duration.from_micros(max(1, int(left * 1e6))))

    def newest_command(self):
        """The newest command since the last call, or None (free-run robots)."""
        return _newest(self._cmd)
