//! Changes to the nominal world, for robustness: a fixed change an
//! evaluation runs under (`scoop-sim eval --friction 0.6 ...`), or domain
//! randomisation in training, which draws one change per episode from
//! ranges (as legged_gym does: friction, mass, motor strength, gains,
//! latency, sensor noise, pushes). The nominal world is the one every
//! model was trained in so far; [`Dynamics::NOMINAL`] builds and steps it
//! bit for bit as before.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use scoop_toss::observation::{GRAVITY, Observation, RobotState};
use scoop_toss::robot::{DECIMATION, PHYSICS_DT};

/// Random velocity kicks to the trunk.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Push {
    /// Time between kicks, s.
    pub interval_s: f32,
    /// Largest horizontal velocity change of a kick, m/s (uniform per axis).
    pub max_speed: f32,
}

/// One world's changes from nominal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dynamics {
    /// The effective foot-ground friction coefficient (`None`: nominal,
    /// 1.0). Set, the feet's friction multiplies with the other collider's
    /// (the ground's is 1.0), so it also changes the feet's grip on objects
    /// (nominal averages the two).
    pub foot_friction: Option<f32>,
    /// Factor on the trunk's mass and inertia.
    pub mass_scale: f32,
    /// Extra mass at the trunk's centre of mass, kg (a payload).
    pub payload_kg: f32,
    /// Factor on every joint torque (motor strength; the torque limit still
    /// holds).
    pub motor_strength: f32,
    /// Factors on the PD gains.
    pub kp_scale: f32,
    /// See [`Dynamics::kp_scale`].
    pub kd_scale: f32,
    /// Physics substeps (5 ms each) between a policy step and its targets
    /// taking effect, `0..=DECIMATION`.
    pub latency_substeps: u32,
    /// Factor on the sensor noise scales ([`NOISE_SCALES`]); 0: none.
    pub obs_noise: f32,
    /// Kicks to the trunk.
    pub push: Option<Push>,
}

/// Uniform sensor noise per observation channel at level 1 (legged_gym's
/// `noise_scales` where it has the channel): gravity 0.05, gyro 0.2 rad/s,
/// joint positions 0.01 rad, joint velocities 1.5 rad/s; the accelerometer
/// 0.5 m/s^2 and the target position 0.01 m (perception) are this
/// project's. The previous action is the controller's own, not measured.
pub const NOISE_SCALES: NoiseScales =
    NoiseScales { gravity: 0.05, gyro: 0.2, accel: 0.5, joint_position: 0.01, joint_velocity: 1.5, target: 0.01 };

/// See [`NOISE_SCALES`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseScales {
    /// Projected gravity (unit vector).
    pub gravity: f32,
    /// Base angular velocity, rad/s.
    pub gyro: f32,
    /// Accelerometer, m/s^2.
    pub accel: f32,
    /// Joint positions, rad.
    pub joint_position: f32,
    /// Joint velocities, rad/s.
    pub joint_velocity: f32,
    /// Target position in the base frame, m.
    pub target: f32,
}

impl Default for Dynamics {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl Dynamics {
    /// No change.
    pub const NOMINAL: Self = Self {
        foot_friction: None,
        mass_scale: 1.0,
        payload_kg: 0.0,
        motor_strength: 1.0,
        kp_scale: 1.0,
        kd_scale: 1.0,
        latency_substeps: 0,
        obs_noise: 0.0,
        push: None,
    };

    /// Whether the robot's build changes (friction, mass).
    pub fn changes_build(&self) -> bool {
        self.foot_friction.is_some() || self.mass_scale != 1.0 || self.payload_kg != 0.0
    }

    /// The latency, ms.
    pub fn latency_ms(&self) -> f32 {
        self.latency_substeps as f32 * PHYSICS_DT * 1000.0
    }

    /// Substeps for a latency of `ms` (rounded, at most one policy period).
    pub fn substeps_for_ms(ms: f32) -> u32 {
        ((ms / (PHYSICS_DT * 1000.0)).round().max(0.0) as u32).min(DECIMATION as u32)
    }

    /// A short description of what differs from nominal ("nominal" if
    /// nothing).
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(f) = self.foot_friction {
            parts.push(format!("foot friction {f:.2}"));
        }
        if self.mass_scale != 1.0 {
            parts.push(format!("trunk mass x{:.2}", self.mass_scale));
        }
        if self.payload_kg != 0.0 {
            parts.push(format!("payload {:.2} kg", self.payload_kg));
        }
        if self.motor_strength != 1.0 {
            parts.push(format!("motor strength x{:.2}", self.motor_strength));
        }
        if self.kp_scale != 1.0 || self.kd_scale != 1.0 {
            parts.push(format!("gains x{:.2}/x{:.2}", self.kp_scale, self.kd_scale));
        }
        if self.latency_substeps > 0 {
            parts.push(format!("latency {:.0} ms", self.latency_ms()));
        }
        if self.obs_noise > 0.0 {
            parts.push(format!("sensor noise x{:.2}", self.obs_noise));
        }
        if let Some(p) = self.push {
            parts.push(format!("pushes of {:.2} m/s every {:.1} s", p.max_speed, p.interval_s));
        }
        if parts.is_empty() { "nominal".into() } else { parts.join(", ") }
    }

    /// The robot state as noisy sensors report it (uniform noise,
    /// [`NOISE_SCALES`] times [`Dynamics::obs_noise`], on the gyro, the
    /// accelerometer and the joint encoders). The observation built from it
    /// and [`Dynamics::noisy_target`] is consistent (its scoop distance is
    /// the one those readings give).
    pub fn noisy_state(&self, state: &RobotState, rng: &mut Xoshiro256PlusPlus) -> RobotState {
        let mut s = *state;
        if self.obs_noise <= 0.0 {
            return s;
        }
        let n = &NOISE_SCALES;
        let mut add = |v: &mut [f32], scale: f32| {
            for x in v {
                *x += self.obs_noise * scale * rng.random_range(-1.0..1.0f32);
            }
        };
        add(&mut s.gyro, n.gyro);
        add(&mut s.accel, n.accel);
        add(&mut s.q, n.joint_position);
        add(&mut s.dq, n.joint_velocity);
        s
    }

    /// Adds the attitude estimate's noise to the gravity channel of `obs`.
    pub fn add_gravity_noise(&self, obs: &mut Observation, rng: &mut Xoshiro256PlusPlus) {
        if self.obs_noise <= 0.0 {
            return;
        }
        for v in &mut obs.0[GRAVITY] {
            *v += self.obs_noise * NOISE_SCALES.gravity * rng.random_range(-1.0..1.0f32);
        }
    }

    /// The target position as a noisy perception reports it.
    pub fn noisy_target(&self, target: [f32; 3], rng: &mut Xoshiro256PlusPlus) -> [f32; 3] {
        if self.obs_noise <= 0.0 {
            return target;
        }
        let s = self.obs_noise * NOISE_SCALES.target;
        target.map(|v| v + s * rng.random_range(-1.0..1.0f32))
    }
}

/// Domain randomisation: ranges each episode draws its [`Dynamics`] from
/// (uniform; `None`: nominal).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Randomization {
    /// Foot-ground friction range.
    pub friction: Option<(f32, f32)>,
    /// Trunk mass factor range.
    pub mass_scale: Option<(f32, f32)>,
    /// Payload range, kg.
    pub payload_kg: Option<(f32, f32)>,
    /// Motor strength factor range.
    pub motor_strength: Option<(f32, f32)>,
    /// PD gain factor range (kp and kd drawn independently).
    pub gain_scale: Option<(f32, f32)>,
    /// Latency range, ms.
    pub latency_ms: Option<(f32, f32)>,
    /// Sensor noise level (fixed, not drawn).
    pub obs_noise: f32,
    /// Kicks to the trunk.
    pub push: Option<Push>,
}

impl Randomization {
    /// The ranges of the robustness issue (legged_gym-like): friction
    /// 0.4-1.25, trunk mass +-20 %, payload 0-0.5 kg, motor strength
    /// +-10 %, gains +-10 %, latency 0-20 ms, sensor noise level 1, a kick
    /// of up to 0.5 m/s every 8 s.
    pub fn standard() -> Self {
        Self {
            friction: Some((0.4, 1.25)),
            mass_scale: Some((0.8, 1.2)),
            payload_kg: Some((0.0, 0.5)),
            motor_strength: Some((0.9, 1.1)),
            gain_scale: Some((0.9, 1.1)),
            latency_ms: Some((0.0, 20.0)),
            obs_noise: 1.0,
            push: Some(Push { interval_s: 8.0, max_speed: 0.5 }),
        }
    }

    /// The episode's dynamics for `seed` (its own random stream: the
    /// placement's draws are unchanged).
    pub fn draw(&self, seed: u64) -> Dynamics {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x646f_6d61_696e_5f72);
        let mut u = |r: Option<(f32, f32)>, nominal: f32| match r {
            Some((lo, hi)) if hi > lo => rng.random_range(lo..hi),
            Some((lo, _)) => lo,
            None => nominal,
        };
        let friction = self.friction.map(|r| u(Some(r), 1.0));
        Dynamics {
            foot_friction: friction,
            mass_scale: u(self.mass_scale, 1.0),
            payload_kg: u(self.payload_kg, 0.0),
            motor_strength: u(self.motor_strength, 1.0),
            kp_scale: u(self.gain_scale, 1.0),
            kd_scale: u(self.gain_scale, 1.0),
            latency_substeps: Dynamics::substeps_for_ms(u(self.latency_ms, 0.0)),
            obs_noise: self.obs_noise,
            push: self.push,
        }
    }

    /// A short description for the card and the logs.
    pub fn describe(&self) -> String {
        let r = |name: &str, v: Option<(f32, f32)>| v.map(|(a, b)| format!("{name} {a}-{b}"));
        let parts: Vec<String> = [
            r("friction", self.friction),
            r("trunk mass x", self.mass_scale),
            r("payload kg", self.payload_kg),
            r("motor strength x", self.motor_strength),
            r("gains x", self.gain_scale),
            r("latency ms", self.latency_ms),
            (self.obs_noise > 0.0).then(|| format!("sensor noise x{}", self.obs_noise)),
            self.push.map(|p| format!("pushes of {} m/s every {} s", p.max_speed, p.interval_s)),
        ]
        .into_iter()
        .flatten()
        .collect();
        if parts.is_empty() { "none".into() } else { parts.join(", ") }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_stay_in_their_ranges_and_differ_by_seed() {
        let r = Randomization::standard();
        let a = r.draw(1);
        let b = r.draw(2);
        assert_ne!(a, b);
        assert_eq!(r.draw(1), a, "deterministic per seed");
        for s in 0..200 {
            let d = r.draw(s);
            let f = d.foot_friction.unwrap();
            assert!((0.4..1.25).contains(&f), "{f}");
            assert!((0.8..1.2).contains(&d.mass_scale));
            assert!((0.9..1.1).contains(&d.motor_strength) && (0.9..1.1).contains(&d.kp_scale));
            assert!(d.latency_substeps <= DECIMATION as u32);
        }
        assert_eq!(Randomization::default().draw(5), Dynamics::NOMINAL, "no ranges: nominal");
    }

    #[test]
    fn noise_changes_only_measured_channels_within_scale() {
        let d = Dynamics { obs_noise: 1.0, ..Dynamics::NOMINAL };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let clean = RobotState::standing();
        let s = d.noisy_state(&clean, &mut rng);
        for j in 0..scoop_toss::robot::NUM_JOINTS {
            let (dq, q) = ((s.dq[j] - clean.dq[j]).abs(), (s.q[j] - clean.q[j]).abs());
            assert!(dq <= 1.5 && dq > 0.0 && q <= 0.01 && q > 0.0, "joint {j}: {q} {dq}");
        }
        assert_eq!(s.orientation, clean.orientation, "attitude noise goes on the gravity channel");
        let mut o = Observation([0.5; scoop_toss::observation::OBS_DIM]);
        d.add_gravity_noise(&mut o, &mut rng);
        for (i, v) in o.0.iter().enumerate() {
            let changed = (v - 0.5).abs() > 0.0;
            assert_eq!(changed, GRAVITY.contains(&i), "channel {i}");
        }
        assert_eq!(Dynamics::NOMINAL.noisy_state(&clean, &mut rng), clean);
        assert_eq!(Dynamics::substeps_for_ms(20.0), 4);
        assert_eq!(Dynamics::substeps_for_ms(7.0), 1);
        assert_eq!(Dynamics::NOMINAL.describe(), "nominal");
    }
}
