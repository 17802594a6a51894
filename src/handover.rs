//! The hand-over selector: a small state machine that picks the expert from
//! the observation, as an option beside the paper's meta-policy (which picks
//! by network every tick). Approach walks until the target object lies at
//! the ready point ([`crate::kinematics::ready_point`]) with the robot
//! standing still near its default pose; then scoop_toss runs for its
//! motion's length; then the rule looks again (the next target after a
//! load, the same one after a miss).
//!
//! Every number it reads is in the observation the networks get (the
//! target in the base frame, joint positions and velocities), so a
//! meta-policy network can be trained to imitate it.

use crate::expert::Expert;
use crate::observation::{JOINT_POSITIONS, JOINT_VELOCITIES, Observation, TARGET_POSITION};

/// With a walk network ([`crate::policy::HierarchicalPolicy::set_walk`]):
/// it runs in approach's turn while the target lies farther than this from
/// the ready point, m. Measured over 48 main-job episodes in bf16
/// (`sim/examples/handover_episodes.rs --bf16 --walk FILE --walk-distance
/// D`, the shipped walk network): 0.2 / 0.3 / 0.4 / 0.6 m loaded 163 / 200
/// / 205 / 183 cubes with 25 / 18 / 20 / 11 falls, against 126 and 18
/// without.
pub const WALK_DISTANCE: f32 = 0.3;

/// Whether approach's turn goes to the walk network here: the target lies
/// farther than [`WALK_DISTANCE`] from the ready point. The one rule the
/// hierarchy and the meta-policy's training worlds both follow.
pub fn walk_turn(obs: &Observation) -> bool {
    measure(obs).0 > WALK_DISTANCE
}

/// When approach hands over, and for how long scoop_toss then runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandoverRule {
    /// The target within this distance of the ready point (horizontal,
    /// base frame), m.
    pub radius: f32,
    /// Joints within this mean |q - default pose|, rad.
    pub pose: f32,
    /// Joints slower than this mean |dq|, rad/s (the robot stands still).
    pub joint_speed: f32,
    /// Ticks scoop_toss runs once it takes over (its motion and the toss).
    pub scoop_ticks: u32,
    /// Ticks the target may stay within twice `radius` without the rule
    /// being met before scoop_toss takes over anyway (a robot that stops a
    /// little off, or never quite still).
    pub patience_ticks: u32,
    /// Where the target is to lie, from the ready point (ahead, left; m):
    /// the centre of the `radius` disc.
    pub centre: [f32; 2],
}

impl Default for HandoverRule {
    /// Matched to the shipped experts. Approach parks the target about 8
    /// cm right of the ready point, 3 cm beyond it, and circles there
    /// rather than closing the last centimetres (in 24 main-job episodes
    /// 919 of its 1505 s went to the target 4.5-15 cm off the point, most
    /// of them with the target 6-10 cm right and 2-4 cm ahead:
    /// `sim/examples/handover_episodes.rs --time-split`), so the disc sits
    /// there and the shipped scoop_toss loads from there
    /// (`sim/assets/park_motion.json`). Radius 3 cm; the joints within 0.33
    /// rad of the default pose and slower than 2.5 rad/s mean |dq| (the
    /// simulator's arrival rule measured there by
    /// `sim/examples/arrival_loads.rs`: mean |dq| 1.65-2.31 rad/s, 10th to
    /// 90th percentile); 25 steps at the default pose, the 80-step motion,
    /// 25 steps to land the toss.
    fn default() -> Self {
        Self { radius: 0.03, pose: 0.33, joint_speed: 2.5, scoop_ticks: 130, patience_ticks: 100, centre: PARK }
    }
}

/// Where the default rule's disc lies from the ready point (ahead, left;
/// m): where approach parks the target, moved 1 cm further ahead and 0.5 cm
/// further right, towards where the shipped scoop_toss loads most (in 96
/// main-job episodes, int8, hand-overs with the target 8-10 cm right loaded
/// 76-80%, 5-6 cm right 47-65%; 5 cm ahead 78%, 1-2 cm ahead 55-61%). Over
/// seeds 900, 2000 and 3000 (96 episodes each, `handover_episodes --int8
/// --centre AHEAD LEFT`): 1810 loaded with 110 falls here, 1717 with 92 at
/// the former (0.03, -0.08); (0.045, -0.09) and (0.03, -0.09) loaded 584
/// and 575 at seed 2000, against 617 here and 572 there.
pub const PARK: [f32; 2] = [0.04, -0.085];

/// The selector's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handover {
    /// Its rule.
    pub rule: HandoverRule,
    /// Ticks of scoop_toss left (0: approach's turn).
    scoop_left: u32,
    /// Ticks the target has been near without the rule being met.
    near: u32,
}

impl Handover {
    /// A selector starting in approach's turn.
    pub fn new(rule: HandoverRule) -> Self {
        Self { rule, scoop_left: 0, near: 0 }
    }

    /// Back to approach's turn (a new episode, a fault).
    pub fn reset(&mut self) {
        self.scoop_left = 0;
        self.near = 0;
    }

    /// The expert for this tick.
    pub fn choose(&mut self, obs: &Observation) -> Expert {
        if self.scoop_left > 0 {
            self.scoop_left -= 1;
            return Expert::ScoopToss;
        }
        // The target rides in the tray until it counts as collected:
        // scoop_toss holds the default pose there (its motion ends so);
        // approach would chase a target on the robot's own back.
        if target_in_tray(obs) {
            return Expert::ScoopToss;
        }
        let r = &self.rule;
        let (distance, pose, speed) = measure_from(obs, r.centre);
        let arrived = distance < r.radius && pose < r.pose && speed < r.joint_speed;
        self.near = if distance < 2.0 * r.radius { self.near + 1 } else { 0 };
        if arrived || self.near > r.patience_ticks {
            self.near = 0;
            self.scoop_left = r.scoop_ticks.saturating_sub(1);
            return Expert::ScoopToss;
        }
        Expert::Approach
    }
}

/// The target in the trunk's heading frame (ahead, left; m): the base-frame
/// target with the trunk's pitch and roll taken out (from the projected
/// gravity). The ready point lives in that frame; in the base frame a
/// trunk pitched 10 degrees moves a target on the ground about 5 cm.
pub fn level_target(obs: &Observation) -> (f32, f32) {
    use nalgebra::Vector3;
    let x = &obs.0;
    let t = Vector3::from_column_slice(&x[TARGET_POSITION]);
    // Up in the base frame, then the base's x axis made horizontal; a
    // gravity reading too short (or not finite) leaves the base frame.
    let up = (-Vector3::from_column_slice(&x[crate::observation::GRAVITY]))
        .try_normalize(0.5)
        .filter(|u| u.iter().all(|v| v.is_finite()));
    let Some((up, ahead)) = up.and_then(|u| (Vector3::x() - u * u.x).try_normalize(1e-3).map(|f| (u, f))) else {
        return (t.x, t.y);
    };
    (ahead.dot(&t), up.cross(&ahead).dot(&t))
}

/// Whether the target lies over the tray (base frame, within its walls'
/// footprint and above the trunk's middle).
pub fn target_in_tray(obs: &Observation) -> bool {
    use crate::robot::tray;
    let t = &obs.0[TARGET_POSITION];
    let half = tray::WIDTH * 0.5 + 0.02;
    (t[0] - tray::FLOOR_CENTER[0]).abs() < half && (t[1] - tray::FLOOR_CENTER[1]).abs() < half && t[2] > 0.0
}

/// (target's distance from the ready point m, mean |q - default| rad, mean
/// |dq| rad/s) from an observation.
pub fn measure(obs: &Observation) -> (f32, f32, f32) {
    measure_from(obs, [0.0; 2])
}

/// [`measure`] with the distance taken from a point `centre` (ahead, left;
/// m) off the ready point.
pub fn measure_from(obs: &Observation, centre: [f32; 2]) -> (f32, f32, f32) {
    let x = &obs.0;
    let r = crate::kinematics::ready_point();
    let ready = [r[0] + centre[0], r[1] + centre[1]];
    let (ahead, left) = level_target(obs);
    let distance = (ahead - ready[0]).hypot(left - ready[1]);
    let mean_abs = |s: &[f32]| s.iter().map(|v| v.abs()).sum::<f32>() / s.len() as f32;
    (distance, mean_abs(&x[JOINT_POSITIONS]), mean_abs(&x[JOINT_VELOCITIES]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::OBS_DIM;

    fn obs(target: [f32; 2], dq: f32) -> Observation {
        let mut o = Observation([0.0; OBS_DIM]);
        o.0[crate::observation::GRAVITY.start + 2] = -1.0;
        o.0[TARGET_POSITION.start] = target[0];
        o.0[TARGET_POSITION.start + 1] = target[1];
        for v in &mut o.0[JOINT_VELOCITIES] {
            *v = dq;
        }
        o
    }

    /// Where the default rule hands over (the ready point moved to PARK).
    fn place() -> [f32; 2] {
        let r = crate::kinematics::ready_point();
        [r[0] + PARK[0], r[1] + PARK[1]]
    }

    #[test]
    fn the_disc_lies_where_approach_parks_not_at_the_ready_point() {
        let mut h = Handover::new(HandoverRule::default());
        assert_eq!(h.choose(&obs(crate::kinematics::ready_point(), 0.0)), Expert::Approach);
        assert_eq!(h.choose(&obs(place(), 0.0)), Expert::ScoopToss);
        let at_point = HandoverRule { centre: [0.0; 2], ..HandoverRule::default() };
        let mut h = Handover::new(at_point);
        assert_eq!(h.choose(&obs(crate::kinematics::ready_point(), 0.0)), Expert::ScoopToss);
    }

    #[test]
    fn approach_until_arrived_then_scoop_toss_for_its_ticks() {
        let rule = HandoverRule { scoop_ticks: 5, ..HandoverRule::default() };
        let mut h = Handover::new(rule);
        let r = place();
        assert_eq!(h.choose(&obs([1.0, 0.0], 0.0)), Expert::Approach, "far");
        assert_eq!(h.choose(&obs(r, 4.0)), Expert::Approach, "at the point but still walking");
        let picks: Vec<Expert> = (0..6).map(|_| h.choose(&obs(r, 0.0))).collect();
        assert!(picks[..5].iter().all(|&e| e == Expert::ScoopToss), "{picks:?}");
        assert_eq!(picks[5], Expert::ScoopToss, "still arrived: scoops again");
        // The motion moves the cube away: scoop_toss keeps its ticks.
        let mut h = Handover::new(rule);
        assert_eq!(h.choose(&obs(r, 0.0)), Expert::ScoopToss);
        let during: Vec<Expert> = (0..4).map(|_| h.choose(&obs([2.0, 2.0], 3.0))).collect();
        assert!(during.iter().all(|&e| e == Expert::ScoopToss));
        assert_eq!(h.choose(&obs([2.0, 2.0], 3.0)), Expert::Approach, "its ticks are over");
    }

    #[test]
    fn the_target_is_levelled_by_the_trunk_pitch() {
        // Trunk pitched nose-down by 10 deg: gravity in the base frame tilts
        // toward +x; a target 0.4 m ahead and 0.28 m below the trunk on a
        // level ground reads differently in the base frame.
        let p = 10f32.to_radians();
        let mut o = obs([0.0, 0.0], 0.0);
        let g = crate::observation::GRAVITY.start;
        o.0[g] = p.sin();
        o.0[g + 2] = -p.cos();
        // World (heading frame) target (0.4, 0, -0.28) into the base frame
        // (rotation about y by the pitch).
        let (xw, zw) = (0.4f32, -0.28f32);
        o.0[TARGET_POSITION.start] = p.cos() * xw - p.sin() * zw;
        o.0[TARGET_POSITION.start + 2] = p.sin() * xw + p.cos() * zw;
        let (ahead, left) = level_target(&o);
        assert!((ahead - 0.4).abs() < 1e-4 && left.abs() < 1e-4, "{ahead} {left}");
        assert!((o.0[TARGET_POSITION.start] - 0.4).abs() > 0.04, "the base frame is off by about 5 cm");
    }

    #[test]
    fn a_target_in_the_tray_keeps_scoop_toss_holding() {
        let mut h = Handover::new(HandoverRule::default());
        let t = crate::robot::tray::FLOOR_CENTER;
        let mut o = obs([t[0], t[1]], 3.0);
        o.0[TARGET_POSITION.start + 2] = t[2] + 0.03;
        assert!(target_in_tray(&o));
        assert_eq!(h.choose(&o), Expert::ScoopToss);
        o.0[TARGET_POSITION.start + 2] = -0.3;
        assert!(!target_in_tray(&o), "on the ground behind the robot is not in the tray");
        assert_eq!(h.choose(&o), Expert::Approach);
    }

    #[test]
    fn a_robot_that_hovers_near_the_point_gets_scoop_toss_after_its_patience() {
        let rule = HandoverRule { patience_ticks: 3, ..HandoverRule::default() };
        let mut h = Handover::new(rule);
        let r = place();
        let near = obs([r[0] + 0.045, r[1]], 4.0);
        let picks: Vec<Expert> = (0..4).map(|_| h.choose(&near)).collect();
        assert_eq!(picks, [Expert::Approach, Expert::Approach, Expert::Approach, Expert::ScoopToss]);
    }
}
