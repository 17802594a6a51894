//! Scripted cases: worlds with an object placed in the scoop or the tray,
//! and open-loop joint motions (a toss swing, a shake). Used by the tests,
//! the viewer and as smoke checks of the physics.

use rapier3d::prelude::*;
use scoop_toss::robot::{ACTION_SCALE, DEFAULT_POSE, Leg, NUM_JOINTS, Q_MAX, Q_MIN, scoop, tray};

use crate::physics::config::SceneConfig;
use crate::physics::objects::ObjectKind;
use crate::physics::world::World;

/// The action that commands joint targets `q` (inverse of the contract's
/// action mapping, before clamping).
pub fn action_for_targets(q: &[f32; NUM_JOINTS]) -> [f32; NUM_JOINTS] {
    core::array::from_fn(|j| (q[j] - DEFAULT_POSE[j]) / ACTION_SCALE)
}

/// A world with `kind` resting on the scoop floor of the robot standing at
/// the default pose (object placed 2 mm above the floor at the scoop centre;
/// the robot and the object are let settle for 0.5 s).
pub fn world_with_object_in_scoop(kind: ObjectKind) -> World {
    let c = SceneConfig::default();
    world_with_object_in_scoop_with(kind, c.solver_iterations, c.armature)
}

/// [`world_with_object_in_scoop`] with other solver settings (sweeps).
pub fn world_with_object_in_scoop_with(kind: ObjectKind, solver_iterations: usize, armature: f32) -> World {
    let cfg = SceneConfig { solver_iterations, armature, ..SceneConfig::fixed(vec![(kind, [2.0, 2.0, 0.1])]) };
    let mut w = World::new(cfg, 0);
    settle(&mut w, 25);
    let calf = *w.physics().bodies[w.handles().scoop_body()].position();
    let n = Vec3::from(scoop::FLOOR_NORMAL);
    let up = -kind.shape().compute_local_aabb().mins.z;
    let p = calf.transform_point(Vec3::from(scoop::CENTER) + n * (up + 0.002));
    w.set_object(0, p.to_array(), [0.0; 3]);
    settle(&mut w, 25);
    w
}

/// A world with `kind` resting on the tray floor (settled for 0.5 s).
pub fn world_with_object_in_tray(kind: ObjectKind) -> World {
    let mut w = World::new(SceneConfig::fixed(vec![(kind, [2.0, 2.0, 0.1])]), 0);
    settle(&mut w, 25);
    let up = -kind.shape().compute_local_aabb().mins.z;
    let c = tray::FLOOR_CENTER;
    let p = w.trunk_pose().transform_point(Vec3::new(c[0], c[1], c[2] + up + 0.002));
    w.set_object(0, p.to_array(), [0.0; 3]);
    settle(&mut w, 25);
    w
}

/// Steps `steps` policy steps with zero action.
pub fn settle(w: &mut World, steps: usize) {
    for _ in 0..steps {
        w.step(&[0.0; NUM_JOINTS]);
    }
}

/// Open-loop toss: at policy step `k` (50 Hz), the FR leg first holds the
/// default pose (0.2 s), then swings the thigh forward-up to its limit and
/// extends the knee, flinging what lies in the scoop upwards; the other legs
/// hold the default pose.
pub fn toss_action(k: usize) -> [f32; NUM_JOINTS] {
    let mut q = DEFAULT_POSE;
    let j = Leg::FrontRight.first_joint();
    if k >= 10 {
        q[j + 1] = -0.6;
        q[j + 2] = -0.9;
    }
    action_for_targets(&q)
}

/// Shake: all hips and thighs oscillate around the default pose (amplitude
/// 0.15 rad, 2 Hz), at policy step `k`.
pub fn shake_action(k: usize) -> [f32; NUM_JOINTS] {
    let t = k as f32 * scoop_toss::robot::CONTROL_DT;
    let s = (core::f32::consts::TAU * 2.0 * t).sin();
    let mut q = DEFAULT_POSE;
    for leg in Leg::ALL {
        let j = leg.first_joint();
        q[j] += 0.15 * s * leg.side();
        q[j + 1] += 0.15 * s;
        q[j + 2] -= 0.15 * s;
    }
    action_for_targets(&q)
}

/// Open-loop toss *into the tray*, found by `examples/toss_search.rs` for
/// the cube resting in the scoop of [`world_with_object_in_scoop`]
/// ([`TossParams::LOAD_TOSS`]): the FR leg tucks (thigh -0.10, calf -1.14)
/// for 0.28 s, then flings (thigh -0.57, calf -1.78) while the rear legs
/// crouch (thighs 0.97) to tilt the tray towards the object. Sensitive to
/// the model: re-run the search after model changes.
pub fn load_toss_action(k: usize) -> [f32; NUM_JOINTS] {
    action_for_targets(&TossParams::LOAD_TOSS.targets(k))
}

/// A standard normal draw by Box-Muller from two uniforms (the form the
/// motion searches use, so their documented runs reproduce).
pub fn gauss(rng: &mut impl rand::Rng) -> f32 {
    use rand::RngExt as _;
    let (u, v): (f32, f32) = (rng.random_range(1e-7..1.0), rng.random_range(0.0..1.0));
    (-2.0 * u.ln()).sqrt() * (core::f32::consts::TAU * v).cos()
}

/// An open-loop toss of the cube lying in the scoop, in 8 numbers: the FR
/// leg tucks (thigh, calf, hip: values 0-2) until step `t1` (value 3), then
/// flings (thigh, calf, hip: 4, 5, 7) while the rear thighs crouch to value
/// 6; every other joint holds the default pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TossParams(pub [f32; 8]);

impl TossParams {
    /// [`load_toss_action`] in this form.
    pub const LOAD_TOSS: Self = Self([-0.101, -1.137, -0.142, 14.0, -0.571, -1.776, 0.972, -0.011]);

    /// The range each value is searched in.
    pub const RANGE: [(f32, f32); 8] =
        [(-0.6, 0.8), (-2.7, -1.0), (-0.4, 0.4), (3.0, 30.0), (-0.68, 2.0), (-2.7, -0.9), (0.6, 1.6), (-0.4, 0.4)];

    /// Joint targets at policy step `k`.
    pub fn targets(&self, k: usize) -> [f32; NUM_JOINTS] {
        let p = &self.0;
        let mut q = DEFAULT_POSE;
        let j = Leg::FrontRight.first_joint();
        let (thigh, calf, hip) = if (k as f32) < p[3] { (p[0], p[1], p[2]) } else { (p[4], p[5], p[7]) };
        q[j] = hip;
        q[j + 1] = thigh;
        q[j + 2] = calf;
        q[Leg::RearLeft.first_joint() + 1] = p[6];
        q[Leg::RearRight.first_joint() + 1] = p[6];
        core::array::from_fn(|i| q[i].clamp(Q_MIN[i], Q_MAX[i]))
    }

    /// Uniform in [`TossParams::RANGE`].
    pub fn random(rng: &mut impl rand::Rng) -> Self {
        use rand::RngExt as _;
        Self(core::array::from_fn(|i| rng.random_range(Self::RANGE[i].0..Self::RANGE[i].1)))
    }

    /// Gaussian step of `sigma` times each range, clamped into it.
    pub fn perturbed(&self, rng: &mut impl rand::Rng, sigma: f32) -> Self {
        Self(core::array::from_fn(|i| {
            let (lo, hi) = Self::RANGE[i];
            (self.0[i] + gauss(rng) * sigma * (hi - lo)).clamp(lo, hi)
        }))
    }
}

/// Values per keyframe of a [`keyframe_targets`] motion: FR hip, FR thigh,
/// FR calf, FL thigh, FL calf, rear thighs, rear calves (the rear legs move
/// together: a lunge or a crouch).
pub const KEY: usize = 7;
/// Keyframes per motion.
pub const NK: usize = 4;
/// Motion parameters: `NK` keyframes of `KEY` targets, then the `NK`
/// durations (policy steps) of the ramps into them.
pub const NP: usize = NK * KEY + NK;

/// The default pose as a keyframe.
fn default_key() -> [f32; KEY] {
    let (fr, fl, rl) = (Leg::FrontRight.first_joint(), Leg::FrontLeft.first_joint(), Leg::RearLeft.first_joint());
    [
        DEFAULT_POSE[fr],
        DEFAULT_POSE[fr + 1],
        DEFAULT_POSE[fr + 2],
        DEFAULT_POSE[fl + 1],
        DEFAULT_POSE[fl + 2],
        DEFAULT_POSE[rl + 1],
        DEFAULT_POSE[rl + 2],
    ]
}

/// Joint targets at policy step `k` of the motion `p`: from the default pose
/// a linear ramp into each keyframe in turn, then the last one held.
pub fn keyframe_targets(p: &[f32; NP], k: usize) -> [f32; NUM_JOINTS] {
    let key = |i: usize| -> [f32; KEY] {
        if i == 0 { default_key() } else { core::array::from_fn(|j| p[(i - 1) * KEY + j]) }
    };
    let mut v = key(NK);
    let mut start = 0.0;
    for i in 0..NK {
        let dur = p[NK * KEY + i];
        let kf = k as f32;
        if kf < start + dur {
            let s = (kf - start) / dur.max(1.0);
            let (a, b) = (key(i), key(i + 1));
            v = core::array::from_fn(|j| a[j] + (b[j] - a[j]) * s);
            break;
        }
        start += dur;
    }
    let fr = Leg::FrontRight.first_joint();
    let mut q = DEFAULT_POSE;
    q[fr] = v[0];
    q[fr + 1] = v[1];
    q[fr + 2] = v[2];
    q[Leg::FrontLeft.first_joint() + 1] = v[3];
    q[Leg::FrontLeft.first_joint() + 2] = v[4];
    for leg in [Leg::RearLeft, Leg::RearRight] {
        q[leg.first_joint() + 1] = v[5];
        q[leg.first_joint() + 2] = v[6];
    }
    core::array::from_fn(|j| q[j].clamp(Q_MIN[j], Q_MAX[j]))
}

/// An open-loop scoop of a cube lying 5 cm in front of the scoop tip
/// ([`world_with_cube_in_front`]), found by `examples/ground_scoop_search.rs`
/// (seeded from a motion found with the scoop 1 cm lower, 123 of 1500
/// samples of its evolution strategy scooped). The trunk drops and the lip
/// flips the cube up over the ramp into the scoop. An open-loop motion for
/// one cube position (the first one found failed with the cube 1 cm nearer
/// or farther): a proof that the scene allows a ground scoop, not a
/// controller.
pub const GROUND_SCOOP: [f32; NP] = [
    -0.487_979,
    -0.549_746_5,
    -2.497_309_2,
    1.205_396,
    -2.064_884_2,
    1.560_184_8,
    -2.110_055, // key 1
    0.326_739_2,
    1.661_661_1,
    -1.151_399_6,
    0.617_608_4,
    -1.981_500_5,
    0.988_076_03,
    -0.923_272_67, // key 2
    0.394_334_05,
    -0.542_950_3,
    -2.221_845,
    0.2,
    -1.248_568_3,
    0.838_574_2,
    -1.481_997_1, // key 3
    0.439_504_1,
    0.490_511_75,
    -1.156_274_4,
    0.526_116_5,
    -2.398_176_4,
    0.649_649_2,
    -2.236_187_7, // key 4
    3.525_509_8,
    26.018_364,
    2.114_779,
    11.537_229, // ramp durations, steps
];

/// A world with the settled robot and a cube at rest on the ground, its
/// centre `d` in front of the scoop tip (along the trunk heading).
pub fn world_with_cube_in_front(d: f32) -> World {
    world_with_cube_at(d, 0.0, 0.0)
}

/// [`world_with_cube_in_front`] with the cube also `lateral` m to the left
/// (trunk frame) and turned `yaw` rad about the vertical.
pub fn world_with_cube_at(ahead: f32, lateral: f32, yaw: f32) -> World {
    let mut w = World::new(SceneConfig::fixed(vec![(ObjectKind::Cube, [2.0, 2.0, 0.021])]), 0);
    settle(&mut w, 25);
    let (tip, f, left) = scoop_tip_frame(&w);
    let c = tip + f * ahead + left * lateral;
    w.set_object(0, [c.x, c.y, ObjectKind::Cube.rest_height() + 0.001], [0.0; 3]);
    if yaw != 0.0 {
        w.set_object_yaw(0, yaw);
    }
    settle(&mut w, 25);
    w
}

/// The scoop tip (the middle of the floor's mouth edge) in the world, and
/// the trunk's heading and its left on the ground plane (unit vectors).
pub fn scoop_tip_frame(w: &World) -> (Vec3, Vec3, Vec3) {
    let calf = *w.physics().bodies[w.handles().scoop_body()].position();
    let lip = Vec3::from(scoop::MOUNT) + Vec3::from(scoop::FLOOR_DIR) * scoop::SIDE_WIDTH;
    let f = w.trunk_pose().rotation * Vec3::X;
    let f = Vec3::new(f.x, f.y, 0.0).normalize();
    (calf.transform_point(lip), f, Vec3::new(-f.y, f.x, 0.0))
}

/// Object `i`'s centre relative to the scoop tip on the ground plane:
/// (ahead along the heading, to the left), m.
pub fn object_from_scoop_tip(w: &World, i: usize) -> (f32, f32) {
    let (tip, f, left) = scoop_tip_frame(w);
    let d = Vec3::from(w.object_position(i)) - tip;
    (d.dot(f), d.dot(left))
}

/// Object `i`'s centre in the scoop floor frame: (along the floor from the
/// mount towards the mouth, across, above the floor's top face), m.
pub fn object_in_scoop_coords(w: &World, i: usize) -> Vec3 {
    let calf = *w.physics().bodies[w.handles().scoop_body()].position();
    let p = calf.inverse_transform_point(Vec3::from(w.object_position(i))) - Vec3::from(scoop::MOUNT);
    Vec3::new(p.dot(Vec3::from(scoop::FLOOR_DIR)), p.y, p.dot(Vec3::from(scoop::FLOOR_NORMAL)))
}

/// Object `i` is in the scoop: its centre over the floor's footprint, above
/// the floor and below the wall tops, and off the ground.
pub fn object_in_scoop(w: &World, i: usize) -> bool {
    let c = object_in_scoop_coords(w, i);
    (0.0..scoop::SIDE_WIDTH).contains(&c.x)
        && c.y.abs() < scoop::FRONT_WIDTH * 0.5
        && (0.0..scoop::HEIGHT).contains(&c.z)
        && w.object_position(i)[2] > ObjectKind::Cube.rest_height() + 0.01
}

/// Policy steps of [`GROUND_SCOOP`] before [`DEMO_TOSS`] takes over (its
/// ramps end at step 43; the cube lies in the scoop).
pub const SCOOP_STEPS: usize = 44;

/// The toss that continues [`GROUND_SCOOP`] into the tray, found by
/// `examples/demo_toss_search.rs -- 2560 44 0.2 8` from the state after
/// [`SCOOP_STEPS`] steps (the cube in the scoop): the candidate that left
/// the cube in the tray of the standing robot in 8 of 8 runs with Gaussian
/// noise of std 0.2 on every action (the first toss found, which loaded
/// without noise, did in 2 of 8; the in-scoop [`TossParams::LOAD_TOSS`]
/// drops the cube from there). Tuck for 18 steps, fling, rear legs
/// crouched.
pub const DEMO_TOSS: TossParams = TossParams([
    -0.492_170_54,
    -1.439_544_7,
    -0.019_143_663,
    18.466_171,
    -0.259_093_7,
    -1.546_220_5,
    1.100_827,
    0.028_940_741,
]);

/// The demonstration's scoop ([`Motion::DEMO`]): [`GROUND_SCOOP`] refined
/// by `examples/robust_demo_search.rs -- 120 32 32 0.02` (cross-entropy
/// search over the whole scoop-and-toss, each generation scored on 32 fresh
/// cube placements 5 +- 2 cm ahead of the settled scoop tip, +- 2 cm
/// sideways, any yaw; 1217 s on 2 cores). On 200 held-out placements it
/// loads 182 (91%, 0 falls); [`Motion::FIRST`] loads 25 of them.
#[rustfmt::skip]
pub const LEVEL0_SCOOP: [f32; NP] = [
    -0.5095934, -0.54894644, -2.5777438, 1.1875256, -2.0167303, 1.603351, -1.9960493, // key 1
    0.33359987, 1.6935496, -1.196167, 0.519377, -1.8210441, 1.1419977, -1.0615999, // key 2
    0.46717587, -0.6076269, -2.1247442, 0.010476418, -1.3191354, 0.83229715, -1.4555184, // key 3
    0.3525111, 0.6613266, -1.1535408, 0.5093781, -2.2850523, 0.59437716, -2.380828, // key 4
    3.0747056, 24.431171, 5.8645573, 8.83098, // ramp durations, steps
];

/// The toss that continues [`LEVEL0_SCOOP`], found with it.
pub const LEVEL0_TOSS: TossParams =
    TossParams([-0.44169524, -1.577709, -0.025234114, 15.042752, -0.35101363, -1.6849914, 1.1051952, -0.0006911234]);

/// The hand-over's scoop ([`Motion::HANDOVER`]): [`LEVEL0_SCOOP`] refined
/// for where the approach expert hands over: `examples/robust_demo_search.rs
/// -- 40 24 24 0.02 OUT demo 0 APPROACH 25 0.045,0.2,0.33` (each generation
/// scored on 24 hand-over states of the approach expert shipped in
/// `models/`, cubes within 1.5 m, the arrival rule: within 4.5 cm of the
/// ready point, trunk below 0.2 m/s, joints within 0.33 rad of the default
/// pose; the default pose held 25 steps, then the motion; 313 s on 2
/// cores). On 200 held-out hand-overs it loads 145 (1 fall);
/// [`Motion::DEMO`] loads 10 of them. The search's output, with these
/// figures, is `sim/assets/handover_motion.json`.
#[rustfmt::skip]
pub const HANDOVER_SCOOP: [f32; NP] = [
    -0.5645968, -0.5415028, -2.5983512, 1.2623839, -2.042065, 1.6154753, -2.0042193, // key 1
    0.33475605, 1.7203995, -1.1054207, 0.56281835, -1.7721187, 1.172678, -1.0632843, // key 2
    0.44518077, -0.55802894, -2.1100538, 0.053490557, -1.3287349, 0.89702475, -1.3939222, // key 3
    0.29373446, 0.6252077, -1.1208255, 0.41844955, -2.2642803, 0.5452318, -2.3601067, // key 4
    3.16183, 24.192966, 7.0345726, 8.954421, // ramp durations, steps
];

/// The toss that continues [`HANDOVER_SCOOP`], found with it.
pub const HANDOVER_TOSS: TossParams =
    TossParams([-0.4533509, -1.5676875, -0.029967217, 14.956322, -0.42245, -1.7135146, 1.1013052, 0.027584989]);

/// Steps at the default pose between the hand-over and
/// [`Motion::HANDOVER`] (the robot stops swaying from its gait).
pub const HANDOVER_SETTLE_STEPS: usize = 25;

/// Policy steps of the demonstration's motion ([`demo_targets`]); from
/// there on it stands at the default pose, the cube held in the tray.
pub const DEMO_STEPS: usize = SCOOP_STEPS + 36;

/// An open-loop scoop-and-toss: a [`keyframe_targets`] scoop for
/// [`SCOOP_STEPS`] steps, then a toss until [`DEMO_STEPS`], then the default
/// pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// The scoop's keyframes and ramp durations.
    pub scoop: [f32; NP],
    /// The toss.
    pub toss: TossParams,
}

impl Motion {
    /// The first demonstration: [`GROUND_SCOOP`] then [`DEMO_TOSS`], for
    /// the one cube position it was searched at (the seed of
    /// `examples/robust_demo_search.rs`).
    pub const FIRST: Self = Self { scoop: GROUND_SCOOP, toss: DEMO_TOSS };

    /// The demonstration: [`LEVEL0_SCOOP`] then [`LEVEL0_TOSS`].
    pub const DEMO: Self = Self { scoop: LEVEL0_SCOOP, toss: LEVEL0_TOSS };

    /// The hand-over's motion: [`HANDOVER_SCOOP`] then [`HANDOVER_TOSS`],
    /// after [`HANDOVER_SETTLE_STEPS`] at the default pose.
    pub const HANDOVER: Self = Self { scoop: HANDOVER_SCOOP, toss: HANDOVER_TOSS };

    /// The motion's numbers as JSON fields `scoop` and `toss` (the form
    /// the motion searches write).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({ "scoop": self.scoop.to_vec(), "toss": self.toss.0.to_vec() })
    }

    /// A motion from the `scoop` and `toss` fields of `v` ([`Motion::to_json`]).
    ///
    /// # Errors
    /// If a field is missing or has the wrong count of numbers.
    pub fn from_json(v: &serde_json::Value) -> Result<Self, String> {
        let nums = |k: &str| -> Vec<f32> {
            v[k].as_array().map(|a| a.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect()).unwrap_or_default()
        };
        let scoop: [f32; NP] = nums("scoop").try_into().map_err(|_| format!("scoop needs {NP} values"))?;
        let toss: [f32; 8] = nums("toss").try_into().map_err(|_| "toss needs 8 values".to_string())?;
        Ok(Self { scoop, toss: TossParams(toss) })
    }

    /// A motion from a JSON file of the motion searches (its `scoop` and
    /// `toss`; other fields are ignored).
    pub fn read(path: impl AsRef<std::path::Path>) -> crate::Result<Self> {
        let p = path.as_ref();
        let text = std::fs::read_to_string(p).map_err(crate::Error::io(&p))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(crate::Error::json(p))?;
        Self::from_json(&v).map_err(|e| crate::Error::Options(format!("{}: {e}", p.display())))
    }

    /// Joint targets at policy step `k`.
    pub fn targets(&self, k: usize) -> [f32; NUM_JOINTS] {
        match k {
            k if k < SCOOP_STEPS => keyframe_targets(&self.scoop, k),
            k if k < DEMO_STEPS => self.toss.targets(k - SCOOP_STEPS),
            _ => DEFAULT_POSE,
        }
    }
}

/// The scripted demonstration of the whole task, as joint targets at policy
/// step `k`: the ground scoop of a cube 5 cm in front of the scoop tip
/// ([`world_with_cube_in_front`]), then the toss into the tray.
pub fn demo_targets(k: usize) -> [f32; NUM_JOINTS] {
    Motion::DEMO.targets(k)
}

/// States taken along the demonstration ([`demo_targets`]), one every
/// [`DEMO_STRIDE`] policy steps: from the cube on the ground (state 0)
/// through the cube entering the scoop (about state 15) and the tuck to the
/// fling (the last state, before the cube reaches the tray).
pub const DEMO_STATES: usize = 30;
/// Policy steps between two demonstration states.
pub const DEMO_STRIDE: usize = 2;

/// The demonstration's states ([`DEMO_STATES`] of them), computed once per
/// process: the starts of `SceneConfig::ground_scoop_fraction`.
pub fn ground_scoop_starts() -> std::sync::Arc<[crate::physics::world::Snapshot]> {
    static STARTS: std::sync::OnceLock<std::sync::Arc<[crate::physics::world::Snapshot]>> = std::sync::OnceLock::new();
    let starts = STARTS.get_or_init(|| {
        let mut w = world_with_cube_in_front(0.05);
        let mut out = Vec::with_capacity(DEMO_STATES);
        for k in 0..DEMO_STATES * DEMO_STRIDE {
            if k % DEMO_STRIDE == 0 {
                out.push(w.snapshot());
            }
            w.step(&action_for_targets(&demo_targets(k)));
        }
        out.into()
    });
    starts.clone()
}

/// Start states holding the demonstration's states: what a world whose
/// configuration asks for `settled_start` or `ground_scoop_fraction` needs.
pub fn demonstration_starts() -> crate::physics::world::StartStates {
    crate::physics::world::StartStates::demonstration(ground_scoop_starts())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_motion_round_trips_through_json_and_bad_json_is_refused() {
        let v = Motion::DEMO.to_json();
        assert_eq!(Motion::from_json(&v), Ok(Motion::DEMO));
        let mut short = v.clone();
        short["toss"] = serde_json::json!([1.0, 2.0]);
        assert_eq!(Motion::from_json(&short), Err("toss needs 8 values".into()));
        assert!(Motion::from_json(&serde_json::json!({})).is_err());
    }

    #[test]
    fn the_handover_motion_is_the_searched_one_on_file() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/handover_motion.json")).unwrap();
        let m = Motion::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
        let close = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
        assert!(close(&m.scoop, &Motion::HANDOVER.scoop) && close(&m.toss.0, &Motion::HANDOVER.toss.0));
    }
}
