//! Which of the evaluation's targets end in a fall (direction, distance)?
//!
//! `cargo run -p scoop-sim --release --example approach_falls [model]`

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "models/approach.f32.safetensors".into());
    let model = scoop_toss::model::Model::load(&path).expect("model");
    let r = scoop_sim::evaluation::approach::evaluate(
        &model,
        100,
        5.0,
        20_240_601,
        scoop_sim::physics::dynamics::Dynamics::NOMINAL,
    )
    .expect("eval");
    for (i, e) in r.iter().enumerate().filter(|(_, e)| e.fell || !e.success) {
        println!(
            "episode {i}: angle {:.0} deg, distance {:.2} m, fell {}, success {}",
            e.angle_deg, e.distance, e.fell, e.success
        );
    }
}
