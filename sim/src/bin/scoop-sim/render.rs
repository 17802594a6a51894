//! `scoop-sim render`.

use scoop_sim::render::{Recorder, RenderOptions};
use scoop_sim::tasks::scripted;
use scoop_sim::{ObjectKind, SceneConfig, World};
use scoop_toss::robot::NUM_JOINTS;

/// Record a scripted scoop-and-toss swing and write an animated GIF.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output GIF path.
    #[arg(long, default_value = "episode.gif")]
    pub out: String,
    /// Object ("cube", "bucket", "mug", "foam_brick", "potted_meat_can").
    #[arg(long, default_value = "cube")]
    pub object: String,
    /// Seconds to record.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f32,
    /// Script: "load" (toss into the tray) or "swing" (plain upward swing).
    #[arg(long, default_value = "load")]
    pub script: String,
    /// Instead of a script, run this expert model (approach: a target
    /// 2 m away at --angle; scoop_toss: the object 5 cm in front of the
    /// scoop, or in it with --in-scoop).
    #[arg(long)]
    pub policy: Option<std::path::PathBuf>,
    /// With --policy approach: direction of the target, degrees (left +).
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub angle: f32,
    /// With --policy scoop_toss: start with the object in the scoop.
    #[arg(long)]
    pub in_scoop: bool,
}

/// Runs the subcommand.
pub fn run(a: Args) -> anyhow::Result<()> {
    let Args { out, object, seconds, script, policy, angle, in_scoop } = a;
    let Some(kind) = ObjectKind::from_name(&object) else {
        anyhow::bail!("unknown object {object:?}");
    };
    let steps = (seconds / scoop_toss::robot::CONTROL_DT) as usize;
    let (w, rec) = match &policy {
        None => {
            let mut w = scripted::world_with_object_in_scoop(kind);
            let mut rec = Recorder::new(&w);
            for k in 0..steps {
                let a = if script == "swing" { scripted::toss_action(k) } else { scripted::load_toss_action(k) };
                w.step(&a);
                rec.record(&w);
            }
            (w, rec)
        }
        Some(path) => {
            let model = scoop_toss::model::Model::load(path).map_err(scoop_sim::Error::model_file("", path))?;
            let role = model.meta.role;
            if role == scoop_toss::model::Role::Meta {
                anyhow::bail!(
                    "{}: a meta-policy picks experts; render runs an expert (approach or scoop_toss)",
                    path.display()
                );
            }
            let mut cfg = match role {
                scoop_toss::model::Role::Approach => {
                    let a = angle.to_radians();
                    SceneConfig::fixed(vec![(kind, [2.0 * a.cos(), 2.0 * a.sin(), kind.rest_height() + 0.001])])
                }
                _ => SceneConfig {
                    objects: vec![kind],
                    in_scoop_fraction: if in_scoop { 1.0 } else { 0.0 },
                    ..SceneConfig::default()
                },
            };
            cfg.episode.load_time_limit = seconds;
            cfg.episode.timeout = seconds;
            let mut net = scoop_toss::policy::PolicyNetwork::new(&model, role)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            let mut w = World::new(cfg, 1);
            let mut info = w.reset(1);
            let mut rec = Recorder::new(&w);
            let mut a = [0.0f32; NUM_JOINTS];
            for _ in 0..steps {
                net.run(&info.observation, &mut a);
                info = w.step(&a);
                rec.record(&w);
                if info.done.is_some() {
                    break;
                }
            }
            (w, rec)
        }
    };
    rec.write_gif(&out, &RenderOptions::default()).map_err(|e| anyhow::anyhow!("writing {out}: {e}"))?;
    println!(
        "wrote {out} ({} frames), toss height {:.3} m, metrics {:?}",
        rec.len(),
        w.metrics().toss_height,
        w.metrics()
    );
    Ok(())
}
