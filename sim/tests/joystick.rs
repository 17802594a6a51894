//! The joystick mode, scripted: a person's steering stands in as a rule
//! (push the stick toward the nearest cube until it is within reach, then
//! hold the scoop button), the shipped int8 models run in the controller,
//! the simulator supplies the robot. Steering near and pressing the button
//! loads cubes.

use scoop_sim::physics::config::collect_scene;
use scoop_sim::serve::run_episode;
use scoop_toss::controller::{ASSIST_RADIUS, ControllerConfig, RunMode, Selector, TickInput};
use scoop_toss::messages::TeleopMsg;
use scoop_toss::policy::Precision;

#[test]
fn steering_to_a_cube_and_pressing_the_button_loads_it() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/handover");
    let cfg = ControllerConfig {
        mode: RunMode::Teleop,
        auto_start: true,
        selector: Selector::Handover,
        ..Default::default()
    };
    let (mut c, _, _) = scoop_toss::controller::load(&dir, Precision::Int8, cfg).expect("shipped models");
    let mut scene = collect_scene(10);
    scene.episode.timeout = 40.0;
    let (mut loaded, mut pressed_ticks, mut steered_ticks) = (0, 0u32, 0u32);
    let mut seq = 0;
    for (episode, seed) in (0..5u32).zip(40u64..) {
        let mut world = scoop_sim::World::new(scene.clone(), seed);
        let r = run_episode(
            &mut world,
            (episode, seed),
            &mut seq,
            || 0,
            |state, objects| {
                // The person: the nearest uncollected cube, in the base frame.
                let teleop = match objects.nearest_uncollected() {
                    Some([x, y, _]) if x.hypot(y) >= 0.8 * ASSIST_RADIUS => {
                        steered_ticks += 1;
                        let n = x.hypot(y);
                        TeleopMsg { stick: [x / n, y / n], ..TeleopMsg::IDLE }
                    }
                    Some(_) => {
                        pressed_ticks += 1;
                        TeleopMsg { scoop_button: 1, ..TeleopMsg::IDLE }
                    }
                    None => TeleopMsg::IDLE,
                };
                Ok(Some(c.tick(&TickInput { state, objects, teleop: &teleop })))
            },
            |_, _| {},
            |_| {},
        )
        .expect("in-process");
        eprintln!("episode {episode}: {} loaded in {:.1} s, fell {}", r.loaded, r.seconds, r.fell);
        loaded += r.loaded;
    }
    eprintln!("{loaded} loaded; {steered_ticks} ticks steering, {pressed_ticks} with the button held");
    assert!(steered_ticks > 0 && pressed_ticks > 0, "both halves of the script ran");
    assert!(loaded >= 2, "{loaded} cubes loaded in 5 scripted joystick episodes");
}
