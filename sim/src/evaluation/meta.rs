//! `scoop-sim eval meta`: the paper's multi-object evaluation (section 4.3,
//! Table 4). Ten cubes within 5 m, 100 s per episode (ending early when all
//! are loaded or at a fall), the hierarchy choosing the expert every step:
//! objects loaded per episode and the time per object (from the previous
//! load, or the start, to this one, averaged over the loaded objects), for
//! the trained meta-policy, for scoop_toss alone and approach alone, and for
//! any other meta-policy files given (ablations: no STI, no extra bonus).
//!
//! The hierarchy runs through `scoop_toss::policy::HierarchicalPolicy` on
//! `World::step` (the policy level, as the paper evaluates it); `scoop-sim
//! collect` runs the same scene through the controller process.

use rayon::prelude::*;
use scoop_toss::model::{Model, Role};
use scoop_toss::policy::{Expert, HierarchicalPolicy, PolicyNetwork, Precision, Selection};
use scoop_toss::robot::CONTROL_DT;

use crate::physics::world::World;

/// What one episode achieved.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetaEpisode {
    /// Objects loaded.
    pub loaded: u32,
    /// Time each loaded object took (since the previous load or the start), s.
    pub object_times: Vec<f32>,
    /// Steps on which scoop_toss acted, of all steps.
    pub scoop_toss_steps: (u64, u64),
    /// The robot fell.
    pub fell: bool,
}

/// Runs `episodes` episodes of the `objects`-cube scene (seeds from `seed`)
/// with `policy` choosing by `selection`.
pub fn run_episodes(
    policy: &HierarchicalPolicy,
    selection: Selection,
    objects: usize,
    episodes: usize,
    seed: u64,
) -> Vec<MetaEpisode> {
    let scene = crate::physics::config::collect_scene(objects);
    (0..episodes)
        .into_par_iter()
        .map_init(
            || policy.clone(),
            |policy, e| {
                let s = seed + e as u64;
                let mut w = World::new(scene.clone(), s);
                let mut info = w.reset(s);
                let mut out = MetaEpisode::default();
                let (mut last, mut k) = (0.0f32, 0u64);
                while info.done.is_none() {
                    let step = policy.step(&info.observation, selection);
                    out.scoop_toss_steps.0 += (step.expert == Expert::ScoopToss) as u64;
                    info = w.step(&step.action);
                    k += 1;
                    let t = k as f32 * CONTROL_DT;
                    while out.loaded < info.metrics.loaded_objects {
                        out.loaded += 1;
                        out.object_times.push(t - last);
                        last = t;
                    }
                }
                out.scoop_toss_steps.1 = k;
                out.fell = info.metrics.fell;
                out
            },
        )
        .collect()
}

/// Aggregates of a variant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MetaSummary {
    /// Episodes.
    pub episodes: usize,
    /// Mean objects loaded per episode.
    pub loaded: f32,
    /// Mean time per loaded object, s.
    pub time_per_object: Option<f32>,
    /// Share of steps given to scoop_toss.
    pub scoop_toss_share: f32,
    /// Episodes that ended in a fall.
    pub falls: usize,
}

impl MetaSummary {
    /// Of `r`.
    pub fn of(r: &[MetaEpisode]) -> Self {
        let times: Vec<f32> = r.iter().flat_map(|e| e.object_times.iter().copied()).collect();
        let (st, all) = r.iter().fold((0u64, 0u64), |a, e| (a.0 + e.scoop_toss_steps.0, a.1 + e.scoop_toss_steps.1));
        Self {
            episodes: r.len(),
            loaded: r.iter().map(|e| e.loaded as f32).sum::<f32>() / r.len().max(1) as f32,
            time_per_object: (!times.is_empty()).then(|| times.iter().sum::<f32>() / times.len() as f32),
            scoop_toss_share: st as f32 / all.max(1) as f32,
            falls: r.iter().filter(|e| e.fell).count(),
        }
    }

    /// Table cells.
    pub fn cells(&self) -> String {
        format!(
            "{:.2} | {} | {:.0}% | {}",
            self.loaded,
            self.time_per_object.map_or("-".into(), |t| format!("{t:.1}")),
            100.0 * self.scoop_toss_share,
            self.falls
        )
    }
}

/// Runs `scoop-sim eval meta`.
pub fn run_eval(cli: &crate::evaluation::EvalCli, meta_f32: &Model, meta_int8: &Model) -> crate::Result<()> {
    let dir = cli.model_path().parent().map(std::path::Path::to_path_buf).unwrap_or_default();
    // The directory's experts and walk network under `meta`, as the
    // controller loads them.
    let hierarchy = |meta: &Model, precision: Precision| -> crate::Result<HierarchicalPolicy> {
        let load = |role| {
            let p = dir.join(precision.file_name(role));
            Model::load(&p).map_err(crate::Error::model_file("", &p))
        };
        let mut h = HierarchicalPolicy::new(meta, &load(Role::Approach)?, &load(Role::ScoopToss)?)
            .map_err(crate::Error::model("the hierarchy"))?;
        let walk =
            precision.load_walk(&dir).map_err(crate::Error::model_file("", dir.join(precision.walk_file_name())))?;
        h.set_walk(
            walk.map(|m| PolicyNetwork::with_precision(&m, Role::Approach, precision))
                .transpose()
                .map_err(crate::Error::model("the walk network"))?,
        );
        Ok(h)
    };
    let (hf, hq) = (hierarchy(meta_f32, Precision::F32)?, hierarchy(meta_int8, Precision::Int8)?);
    let mut variants: Vec<(String, HierarchicalPolicy, HierarchicalPolicy, Selection)> = vec![
        ("meta".into(), hf.clone(), hq.clone(), Selection::Meta),
        ("hand-over selector".into(), hf.clone(), hq.clone(), Selection::Handover),
        ("scoop_toss only".into(), hf.clone(), hq.clone(), Selection::Forced(Expert::ScoopToss)),
        ("approach only".into(), hf.clone(), hq.clone(), Selection::Forced(Expert::Approach)),
    ];
    for spec in &cli.ablation {
        let (name, path) = spec
            .split_once('=')
            .ok_or_else(|| crate::Error::Options(format!("--ablation {spec}: expected NAME=PATH")))?;
        let m = Model::load(path).map_err(crate::Error::model_file("--ablation", path))?;
        let obs = scoop_toss::quantize::synthetic_observations(2000, 0);
        let q = scoop_toss::quantize::quantize_model(&m, &obs).map_err(crate::Error::model(path))?;
        let (mut a, mut b) = (hf.clone(), hq.clone());
        a.set_meta(&m, Precision::F32).map_err(crate::Error::model(path))?;
        b.set_meta(&q, Precision::Int8).map_err(crate::Error::model(path))?;
        variants.push((name.to_string(), a, b, Selection::Meta));
    }
    let t0 = std::time::Instant::now();
    let mut rows = String::from(
        "| variant | episodes | f32 loaded objects | f32 time per object (s) | f32 scoop_toss steps | f32 falls | int8 loaded objects | int8 time per object (s) | int8 scoop_toss steps | int8 falls |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (name, a, b, sel) in &variants {
        let ra = MetaSummary::of(&run_episodes(a, *sel, cli.objects, cli.episodes, cli.seed));
        let rb = MetaSummary::of(&run_episodes(b, *sel, cli.objects, cli.episodes, cli.seed));
        rows.push_str(&format!("| {name} | {} | {} | {} |\n", ra.episodes, ra.cells(), rb.cells()));
        println!("{name}: f32 {} | int8 {}", ra.cells(), rb.cells());
    }
    println!("{rows}({:.1} s)", t0.elapsed().as_secs_f32());
    let md = format!(
        "`scoop-sim eval meta --model {} --episodes {} --objects {}` (seed {}): the paper's Table 4 protocol, {} cubes within \
         5 m (at least 0.5 m from the base), 100 s per episode, a load counts once the cube stayed 0.5 s in the tray. \
         Time per object = time from the previous load (or the start) to this one, over the loaded objects. \
         Hierarchy through `scoop_toss::policy::HierarchicalPolicy`.\n\nMeta model: content hash {}, trained: {}.\n\n{rows}",
        cli.model_path().display(),
        cli.episodes,
        cli.objects,
        cli.seed,
        cli.objects,
        meta_f32.content_hash().unwrap_or_default(),
        crate::training::log::trained_for(&meta_f32.meta.provenance),
    );
    std::fs::create_dir_all(&cli.out).map_err(crate::Error::io(&cli.out))?;
    std::fs::write(cli.out.join("meta_eval.md"), md).map_err(crate::Error::io(&cli.out.join("meta_eval.md")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary() {
        let e = |loaded, times: Vec<f32>, fell| MetaEpisode {
            loaded,
            object_times: times,
            scoop_toss_steps: (10, 40),
            fell,
        };
        let s = MetaSummary::of(&[e(2, vec![4.0, 6.0], false), e(0, vec![], true)]);
        assert_eq!(s.loaded, 1.0);
        assert_eq!(s.time_per_object, Some(5.0));
        assert_eq!(s.falls, 1);
        assert!((s.scoop_toss_share - 0.25).abs() < 1e-6);
        assert!(s.cells().starts_with("1.00 | 5.0 | 25% | 1"));
    }
}
