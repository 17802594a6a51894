"""Steps sim/assets/go1_scoop.urdf in MuJoCo at dt 0.005 (the same robot the
rapier3d simulator builds) to compare physics steps/s.

    python3 -m venv /tmp/mj && /tmp/mj/bin/pip install mujoco
    PYTHONPATH=clients/python /tmp/mj/bin/python sim/tools/mujoco_bench.py [--noise 2 --steps 2000]
    target/release/scoop-sim bench --worlds 1 --threads 1 --steps 2000 --noise 2   # ours, the same actions

One thread each, one robot, zero actions and then random actions drawn as
`scoop-sim bench --noise` draws them.

Position actuators with the contract's gains and torque limits (joint
order, default pose, gains and limits from the generated
`scoop_toss_peer.messages`, the same constants the controller uses),
elliptic cones with impratio 100 (with MuJoCo's default pyramidal cones the
feet slide out from under the standing robot), a 4 cm 96 g cube on the
floor in front of the scoop.
"""
import argparse
import time

import mujoco
import numpy as np
from scoop_toss_peer import messages as contract

JOINTS = contract.JOINT_NAMES
DEFAULT = np.array(contract.DEFAULT_POSE)
LIMIT = contract.TORQUE_LIMIT
Q_MIN = np.array(contract.Q_MIN)
Q_MAX = np.array(contract.Q_MAX)


def build(path):
    spec = mujoco.MjSpec.from_file(path)
    spec.option.timestep = 0.005
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 100
    trunk = spec.body("trunk")
    trunk.pos = [0, 0, 0.33]
    trunk.add_freejoint()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1], friction=[1.0, 0.005, 0.0001])
    cube = spec.worldbody.add_body(name="cube", pos=[0.45, -0.13, 0.021])
    cube.add_freejoint()
    cube.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02], mass=0.096)
    for j, name in enumerate(JOINTS):
        a = spec.add_actuator(name=name, target=name + "_joint", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=contract.KP, kv=contract.KD)
        a.forcelimited = True
        a.forcerange = [-LIMIT[j], LIMIT[j]]
    model = spec.compile()
    return model


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("urdf", nargs="?", default="sim/assets/go1_scoop.urdf")
    parser.add_argument("--noise", type=float, default=2.0,
                        help="random actions uniform in +-NOISE (action units), redrawn every policy step, as "
                             "`scoop-sim bench --noise`: target = DEFAULT_POSE + ACTION_SCALE * action, clamped")
    parser.add_argument("--steps", type=int, default=2000, help="policy steps (4 physics steps each)")
    args = parser.parse_args()
    model = build(args.urdf)
    data = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[model.joint(n + "_joint").id] for n in JOINTS]
    trunk = model.body("trunk").id
    rng = np.random.default_rng(0)
    for label, noise in [("zero actions (standing)", 0.0), (f"random actions +-{args.noise:g}", args.noise)]:
        mujoco.mj_resetData(model, data)
        data.qpos[qadr] = DEFAULT
        mujoco.mj_forward(model, data)
        steps = 4 * args.steps
        t0 = time.perf_counter()
        for k in range(steps):
            if k % 4 == 0:
                action = rng.uniform(-noise, noise, 12) if noise > 0 else np.zeros(12)
                data.ctrl[:] = np.clip(DEFAULT + contract.ACTION_SCALE * action, Q_MIN, Q_MAX)
            mujoco.mj_step(model, data)
        dt = time.perf_counter() - t0
        print(f"mujoco {mujoco.__version__}, {label}: {steps / dt:.0f} physics steps/s "
              f"({steps / 4 / dt:.0f} policy steps/s), trunk z after {steps * 0.005:.0f} s: "
              f"{data.xpos[trunk][2]:.3f} m")


if __name__ == "__main__":
    main()
