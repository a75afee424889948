#!/usr/bin/env python3
"""MuJoCo's side of `grasplab bench physics --mujoco`: the same hand, object and trials, timed.

    python3 benches/mujoco_physics.py DIR/scene.json DIR/mujoco.json

`grasplab bench physics --mujoco --out DIR` writes DIR/scene.json (the hand's URDF file, the
object, the support, the physics step, the drives, the pads' taxels and every trial's palm pose
and pre-shape, all as GraspLab ran them) and runs this script on it in the same sitting. The
script loads the URDF with MuJoCo's own importer and adds what a URDF cannot say, as close to
GraspLab as MuJoCo allows:

- the palm on a vertical slide joint held by a stiff position servo (GraspLab moves the hand
  kinematically), every hand body gravity compensated (as in GraspLab);
- the pre-shape joints locked where the trial locked them (the joint removed, its child turned);
- one velocity servo per closing joint with GraspLab's law (gain 20 x torque / speed, force
  limited to the profile's torque), mimic couplings as MuJoCo equalities (stiffened, with
  armature 1e-3 on the hand's hinges: without it the soft equalities let the distal links stray);
- no contact between hand links; friction set so MuJoCo's max rule gives the pair values of
  GraspLab's average rule (hand-object, object-support);
- implicitfast integration, an elliptic friction cone with impratio 10, GraspLab's step;
- the same schedule step for step: close, smoothstep lift, hold.

Each trial runs twice: plain, and with one touch sensor per taxel (a box site on the pad,
2 mm thick), the sensor data copied out every step as GraspLab's skin delivers a frame. The
stepping loop alone is timed (model building apart), so both sides count the same span. A trial
is held when the object rose at least `held_fraction` of the lift and still touches the hand.

Needs numpy and mujoco (`pip install mujoco`). Exit status 3 when mujoco is missing.
"""

import json
import sys
import time

try:
    import mujoco
    import numpy as np
except ImportError as missing:  # the Rust side prints this line as it is
    print(f"mujoco is not installed ({missing}): pip install mujoco", file=sys.stderr)
    sys.exit(3)

HAND_TYPE, HAND_AFFINITY = 2, 1
WORLD_TYPE, WORLD_AFFINITY = 1, 3
ARMATURE = 1e-3


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def axis_angle(axis, angle):
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def rotate(q, v):
    """Vector v turned by the unit quaternion q (w, x, y, z)."""
    qv = np.concatenate([[0.0], v])
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_mul(quat_mul(q, qv), conj)[1:]


def build(scene, trial, touch):
    """The trial's model: the URDF as MuJoCo imports it, with what GraspLab adds."""
    spec = mujoco.MjSpec.from_file(scene["urdf"])
    spec.compiler.fusestatic = False
    opt = spec.option
    opt.timestep = scene["dt"]
    opt.gravity = [0.0, 0.0, -scene["gravity"]]
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 10

    hand_bodies = set(scene["hand_links"])
    root = spec.body(scene["root_link"])
    root.pos = trial["root_pose"][:3]
    root.quat = trial["root_pose"][3:]
    up_in_root = rotate(np.array(trial["root_pose"][3:]) * [1, -1, -1, -1], np.array([0.0, 0.0, 1.0]))
    root.add_joint(name="grasplab_lift", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=up_in_root)

    # Locked pre-shape joints: the joint goes, its child body turns by the locked value.
    for name, value in trial["locks"].items():
        joint = spec.joint(name)
        body = joint.parent
        body.quat = quat_mul(np.array(body.quat), axis_angle(joint.axis, value))
        for eq in list(spec.equalities):
            if name in (eq.name1, eq.name2):
                spec.delete(eq)
        spec.delete(joint)
    for eq in spec.equalities:
        eq.solref = [2 * scene["dt"], 1.0]
        eq.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            joint.armature = ARMATURE

    for body in spec.bodies:
        if body.name in hand_bodies:
            body.gravcomp = 1.0
    for k, geom in enumerate(spec.geoms):
        geom.name = geom.name or f"hand_{k}"
        geom.contype, geom.conaffinity = HAND_TYPE, HAND_AFFINITY
        geom.friction = [scene["friction"]["hand"], 0.005, 0.0001]

    support = scene["support"]
    floor = spec.worldbody.add_geom(
        name="support",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[1.0, 1.0, 0.01],
        pos=[0.0, 0.0, support["height"]],
    )
    floor.contype, floor.conaffinity = WORLD_TYPE, WORLD_AFFINITY
    floor.friction = [scene["friction"]["support"], 0.005, 0.0001]

    obj = scene["object"]
    body = spec.worldbody.add_body(name="object", pos=obj["pose"][:3], quat=obj["pose"][3:])
    body.add_freejoint()
    shape = dict(
        cylinder=(mujoco.mjtGeom.mjGEOM_CYLINDER, [obj["radius"], obj["height"] / 2, 0.0]),
        box=(mujoco.mjtGeom.mjGEOM_BOX, obj.get("half_extents", [0, 0, 0])),
        sphere=(mujoco.mjtGeom.mjGEOM_SPHERE, [obj.get("radius", 0), 0.0, 0.0]),
    )[obj["shape"]]
    g = body.add_geom(name="object", type=shape[0], size=shape[1], mass=obj["mass"])
    g.contype, g.conaffinity = WORLD_TYPE, WORLD_AFFINITY
    g.friction = [scene["friction"]["object"], 0.005, 0.0001]

    lift = spec.add_actuator(name="grasplab_lift", target="grasplab_lift", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    lift.set_to_position(kp=1e4, dampratio=1.0)
    lift.forcerange = [-200.0, 200.0]
    lift.forcelimited = True
    for drive in scene["drives"]:
        a = spec.add_actuator(target=drive["joint"], trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_velocity(kv=drive["gain"])
        a.forcerange = [-drive["torque"], drive["torque"]]
        a.forcelimited = True

    if touch:
        for pad in scene["pads"]:
            link = spec.body(pad["link"])
            for k, t in enumerate(pad["taxels"]):
                site = link.add_site(
                    name=f"{pad['name']}_{k}",
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    pos=t["pos"],
                    quat=t["quat"],
                    size=t["half"],
                )
                spec.add_sensor(
                    type=mujoco.mjtSensor.mjSENS_TOUCH,
                    objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname=site.name,
                )
    model = spec.compile()
    return model


def mimic_start(model, data):
    """Joint equalities hold from the first step: followers start where their leaders put them."""
    for e in range(model.neq):
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
            continue
        follower, leader = model.eq_obj1id[e], model.eq_obj2id[e]
        offset, gain = model.eq_data[e][0], model.eq_data[e][1]
        data.qpos[model.jnt_qposadr[follower]] = offset + gain * data.qpos[model.jnt_qposadr[leader]]


def smoothstep(k, steps):
    u = (k + 1) / steps
    return u * u * (3 - 2 * u)


def run(scene, trial, touch):
    t_build = time.perf_counter()
    model = build(scene, trial, touch)
    data = mujoco.MjData(model)
    mimic_start(model, data)
    mujoco.mj_forward(model, data)
    build_s = time.perf_counter() - t_build

    sched = scene["schedule"]
    close, lift_steps, hold = sched["close_steps"], sched["lift_steps"], sched["hold_steps"]
    steps = close + lift_steps + hold
    # Every step's controls, made before the clock starts: the lift target, then the drives.
    ctrl = np.zeros((steps, model.nu))
    ctrl[:, 1:] = [d["speed"] for d in scene["drives"]]
    for k in range(lift_steps):
        ctrl[close + k, 0] = sched["lift_height"] * smoothstep(k, lift_steps)
    ctrl[close + lift_steps:, 0] = sched["lift_height"]

    obj_body = model.body("object").id
    obj_geom = model.geom("object").id
    z0 = data.xipos[obj_body][2]
    hand_geoms = set(int(g) for g in range(model.ngeom) if model.geom_contype[g] == HAND_TYPE)
    frames = np.empty((steps, model.nsensordata)) if touch else None
    grip = 0.0
    t0 = time.perf_counter()
    for k in range(close):
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data)
        if touch:
            frames[k] = data.sensordata
    t_pause = time.perf_counter()
    # Outside the clock: the total normal force on the object at the end of closing.
    force = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if obj_geom in (c.geom1, c.geom2) and ({int(c.geom1), int(c.geom2)} & hand_geoms):
            mujoco.mj_contactForce(model, data, i, force)
            grip += force[0]
    t_resume = time.perf_counter()
    for k in range(close, steps):
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data)
        if touch:
            frames[k] = data.sensordata
    step_s = time.perf_counter() - t0 - (t_resume - t_pause)

    rise = float(data.xipos[obj_body][2] - z0)
    touching = any(
        obj_geom in (data.contact[i].geom1, data.contact[i].geom2)
        and ({int(data.contact[i].geom1), int(data.contact[i].geom2)} & hand_geoms)
        for i in range(data.ncon)
    )
    finite = bool(np.all(np.isfinite(data.qpos)))
    held = finite and touching and rise >= sched["held_fraction"] * sched["lift_height"]
    result = dict(steps=steps, step_s=step_s, build_s=build_s, held=held, rise=rise, grip_force=grip, finite=finite)
    if touch:
        result["sensors"] = int(model.nsensordata)
        result["hold_pad_force"] = float(frames[-1].sum())
    return result


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    with open(sys.argv[1]) as f:
        scene = json.load(f)
    out = dict(mujoco=mujoco.__version__, plain=[], touch=[])
    # One warm-up trial of each kind, as the Rust side warms up.
    run(scene, scene["trials"][0], False)
    run(scene, scene["trials"][0], True)
    for trial in scene["trials"]:
        out["plain"].append(run(scene, trial, False))
        out["touch"].append(run(scene, trial, True))
    with open(sys.argv[2], "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
