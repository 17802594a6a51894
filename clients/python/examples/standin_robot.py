"""A stand-in robot written against the peer contract alone.

It pairs with a running controller (`scoop-controller run`), publishes a
state every tick and moves its joints toward each answering command
(first-order lag, no physics), with one cube ahead so auto mode runs the
networks. Half-way it goes silent for 0.2 s, checks that the controller
damps the motors, then talks again and checks that the controller stands
the robot up again. Exits 1 if any check fails.

    python examples/standin_robot.py --prefix scoop --ticks 400
"""

import argparse
import sys
import time

import iceoryx2 as iox2

from scoop_toss_peer import RobotSide, messages as m

# The codes by the names the contract gives them.
DAMPING = next(code for code, name in m.MODES.items() if name == "damping")
STALE = 1 << next(bit for bit, name in m.FAULTS.items() if name == "stale state")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="scoop", help="service name prefix")
    ap.add_argument("--ticks", type=int, default=400, help="states to publish")
    ap.add_argument("--timeout-ms", type=float, default=50.0,
                    help="wait this long for each answer")
    a = ap.parse_args()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)

    robot = RobotSide(a.prefix)
    ready = robot.wait_ready(10.0)
    if ready is None:
        print("no ready signal from the controller within 10 s", file=sys.stderr)
        return 1
    print(f"controller ready (telemetry sequence {ready.sequence}, mode {m.MODES.get(ready.mode)})")

    q = list(m.DEFAULT_POSE)
    dq = [0.0] * m.NUM_JOINTS
    answered = unanswered = outside = 0
    modes = []
    silence_at = a.ticks // 2
    damped_after_ms = None
    for tick in range(1, a.ticks + 1):
        if tick == silence_at:
            # Silence: no state for 0.2 s; the controller must damp.
            quiet = time.monotonic()
            while time.monotonic() - quiet < 0.2:
                c = robot.newest_command()
                if c is not None and c.mode == DAMPING and c.fault_flags & STALE and damped_after_ms is None:
                    damped_after_ms = 1000.0 * (time.monotonic() - last_state)
                time.sleep(0.001)
        robot.publish_objects([(1.2, 0.1, -0.28)])
        seq = robot.publish_state(q, dq)
        last_state = time.monotonic()
        c = robot.wait_command(seq, a.timeout_ms / 1000.0)
        if c is None:
            unanswered += 1
            continue
        answered += 1
        name = m.MODES.get(c.mode, f"unknown {c.mode}")
        if not modes or modes[-1] != name:
            modes.append(name)
        for j in range(m.NUM_JOINTS):
            t = c.q_target[j]
            if not (m.Q_MIN[j] <= t <= m.Q_MAX[j]):
                outside += 1
            nxt = q[j] + 0.5 * (t - q[j]) if c.kp[j] > 0.0 else q[j]
            dq[j] = (nxt - q[j]) / m.CONTROL_DT
            q[j] = nxt
        time.sleep(0.001)

    damped = "never" if damped_after_ms is None else f"{damped_after_ms:.0f} ms"
    print(f"python robot side: ticks {a.ticks}, answered {answered}, unanswered {unanswered}, "
          f"targets outside the limits {outside}, damped after {damped} of silence, "
          f"modes {' -> '.join(modes)}")
    checks = [
        (unanswered == 0, "every state answered"),
        (outside == 0, "every target within the joint limits"),
        (damped_after_ms is not None, "a silent link is damped"),
        ("auto" in modes, "auto mode reached"),
        (modes[-1] == "auto" and "damping" in modes, "stood up into auto again after the silence"),
    ]
    failed = [what for ok, what in checks if not ok]
    for what in failed:
        print(f"check failed: {what}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
