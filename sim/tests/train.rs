//! The approach task on the simulator as a PPO environment: shapes,
//! scaling, auto-reset, exact checkpoint resume, export -> runtime load.

use scoop_ppo::{StepOut, Trainer, VecEnv as _};
use scoop_sim::tasks::Task as _;
use scoop_sim::tasks::approach::{Approach, ApproachOptions};
use scoop_sim::tasks::meta::Meta;
use scoop_sim::tasks::scoop_toss::ScoopToss;
use scoop_sim::training::card::export_models;
use scoop_sim::training::log::read_progress;
use scoop_sim::training::rl::TaskEnv;
use scoop_sim::training::settings::{RunPaths, RunSettings};
use scoop_sim::training::train::{Drive, train};
use scoop_toss::model::{Model, Role};
use scoop_toss::observation::{OBS_DIM, Observation, ObservationScales};
use scoop_toss::policy::PolicyNetwork;
use scoop_toss::robot::NUM_JOINTS;

fn env(n: usize) -> TaskEnv<Approach> {
    TaskEnv::new(Approach::new(ApproachOptions::default()), n, 3)
}

#[test]
fn desynchronised_starts_spread_the_first_episodes_clocks() {
    let mut obs = vec![0.0; 4 * OBS_DIM];
    let mut plain = env(4);
    plain.reset_all(&mut obs);
    assert!(plain.vec_env().worlds().iter().all(|w| w.steps() == 0));
    let mut e = env(4);
    e.set_desync_starts(true);
    e.reset_all(&mut obs);
    let steps: Vec<u32> = e.vec_env().worlds().iter().map(|w| w.steps()).collect();
    assert!(steps.windows(2).any(|p| p[0] != p[1]), "{steps:?}");
    // Within approach's 20 s limit.
    assert!(steps.iter().all(|&s| s < 1000), "{steps:?}");
}

#[test]
fn shapes_scaling_and_auto_reset() {
    let mut e = env(3);
    assert_eq!((e.num_envs(), e.obs_dim(), e.act_dim()), (3, OBS_DIM, NUM_JOINTS));
    assert!(e.provides_terminal_obs());
    let mut obs = vec![0.0; 3 * OBS_DIM];
    e.reset_all(&mut obs);
    // The observation is the contract one, scaled as the runtime does.
    let w = &e.vec_env().worlds()[1];
    let t = w.target().unwrap();
    let trunk = w.trunk_pose();
    let b = trunk.inverse_transform_point(rapier3d::prelude::Vec3::from(w.object_position(t)));
    let raw = scoop_toss::observation::build_observation(&w.robot_state(), &[0.0; NUM_JOINTS], &b.to_array());
    let mut want = [0.0; OBS_DIM];
    ObservationScales::default().apply(&raw, &mut want);
    for (a, b) in obs[OBS_DIM..2 * OBS_DIM].iter().zip(&want) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    eprintln!("scoop centre at reset: {:?}", w.scoop_center_fk());

    // World 0: object put at the scoop -> success, reset. World 2: a
    // 0.06 s time limit -> time-out with its terminal observation.
    let scoop = e.vec_env().worlds()[0].scoop_center_fk();
    e.vec_env_mut().world_mut(0).set_object(0, scoop, [0.0; 3]);
    let mut cfg = e.vec_env().worlds()[2].config().clone();
    cfg.episode.timeout = 0.06;
    e.vec_env_mut().world_mut(2).set_config(cfg);
    let before = e.vec_env().episode_counts().to_vec();
    let mut out = StepOut::new(3, OBS_DIM, true);
    let zero = vec![0.0; 3 * NUM_JOINTS];
    e.step(&zero, &mut out);
    assert!(out.dones[0] && !out.time_outs[0], "success ends the episode as terminal");
    assert_eq!(out.episodes.len(), 1);
    assert_eq!(out.episodes[0].success, Some(true));
    assert_eq!(e.vec_env().episode_counts()[0], before[0] + 1);
    assert_eq!(e.vec_env().worlds()[0].steps(), 0, "reset");
    assert!(out.rewards.iter().all(|r| r.is_finite()));
    out.episodes.clear();
    e.step(&zero, &mut out);
    assert!(!out.dones[2]);
    e.step(&zero, &mut out);
    assert!(out.dones[2] && out.time_outs[2], "the time limit is a time-out");
    assert!(out.terminal_obs[2 * OBS_DIM..3 * OBS_DIM].iter().any(|&x| x != 0.0));
    assert_eq!(e.take_stats().episodes, 2);
}

#[test]
fn state_saves_only_at_episode_starts_and_restores_the_worlds() {
    let mut a = env(2);
    let mut obs_a = vec![0.0; 2 * OBS_DIM];
    a.reset_all(&mut obs_a);
    let s = a.save_state().expect("fresh worlds save");
    let mut out = StepOut::new(2, OBS_DIM, true);
    a.step(&[0.1; 2 * NUM_JOINTS], &mut out);
    assert!(a.save_state().is_none(), "mid-episode state cannot be saved");
    let mut b = env(2);
    b.load_state(&s).unwrap();
    let mut out_b = StepOut::new(2, OBS_DIM, true);
    b.step(&[0.1; 2 * NUM_JOINTS], &mut out_b);
    assert_eq!(out.obs, out_b.obs);
    assert_eq!(out.rewards, out_b.rewards);
    assert!(b.load_state(&s[..s.len() - 1]).is_err());
    assert!(env(3).load_state(&s).is_err());
}

fn tiny() -> RunSettings {
    RunSettings {
        num_envs: 4,
        steps_per_env: 8,
        seed: 5,
        learning_rate: 1e-3,
        epochs: 1,
        mini_batches: 2,
        entropy_coef: 0.01,
        init_noise_std: 1.0,
        terminate_on_fall: true,
        down_limit: None,
        fall_penalty: -1.0,
        success_bonus: 10.0,
        reg_scale: 0.1,
        dt_scale: true,
        curriculum_start: Some(1.0),
        curriculum_step: Some(0.5),
        curriculum_threshold: Some(0.8),
        curriculum_episodes: Some(2),
        in_scoop_fraction: 0.0,
        experts_provenance: None,
        ground_scoop_fraction: 0.0,
        load_time_limit: None,
        retain: None,
        load_limit_terminal: false,
        backplay_threshold: None,
        backplay_episodes: None,
        backplay_step: None,
        critic_warmup: None,
        separate_grad_clip: false,
        critic_lr: None,
        lr_min: None,
        desync_starts: false,
        imitation_coef: None,
        imitation_decay: None,
        settled_start: false,
        desired_kl: None,
        rear_fraction: 0.0,
        arrival: None,
        arrival_from: None,
        arrival_pose: None,
        arrival_levels: 4,
        arrival_threshold: 0.7,
        arrival_shaping: 0.0,
        arrival_offset: None,
        solver_iterations: 4,
        warm_start: None,
        meta_timeout: Some(2.0),
        single_load_bonus: false,
        experts: None,
        sti_from: None,
        sti_states: None,
        sti_arrival: None,
        sti_takeover: None,
        domain_randomization: false,
        airborne_penalty: 0.0,
        height_limit: None,
        tilt_penalty: 0.0,
        dr_friction: None,
        dr_mass: None,
        dr_payload: None,
        dr_motor: None,
        dr_gains: None,
        dr_latency_ms: None,
        dr_obs_noise: None,
        dr_push: None,
        ablation: scoop_sim::tasks::scoop_toss::Ablation::None,
        changes: Vec::new(),
    }
}

fn drive(iterations: u64, resume: bool) -> Drive {
    Drive {
        iterations,
        checkpoint_every: 1,
        update_threads: 1,
        progress: false,
        log_every: 0,
        resume,
        set_entropy_coef: None,
        set_curriculum_episodes: None,
        set_curriculum_level: None,
        set_fall_penalty: None,
        set_rear_fraction: None,
        record_change: None,
    }
}

/// The CSV without its timing columns.
fn csv_learning(path: &std::path::Path) -> Vec<scoop_sim::training::log::ProgressRow> {
    read_progress(path).iter().map(|r| r.learning()).collect()
}

#[test]
fn tiny_training_checkpoints_and_resumes_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let paths = |name: &str| RunPaths { dir: tmp.path().join(name).join("ckpt"), models: tmp.path().join(name) };
    let (pa, pb) = (paths("a"), paths("b"));
    // a: 2 iterations in one go (checkpoint after each).
    let a = train::<Approach>(&tiny(), &pa, &drive(2, false)).unwrap();
    // b: 1 iteration, stop, resume for the second.
    train::<Approach>(&tiny(), &pb, &drive(1, false)).unwrap();
    assert!(train::<Approach>(&tiny(), &pb, &drive(2, false)).is_err(), "refuses to overwrite a run without --resume");
    let b = train::<Approach>(&tiny(), &pb, &drive(2, true)).unwrap();
    assert_eq!(a.iteration(), 2);
    assert_eq!(a.state(), b.state(), "resumed run diverged");
    assert_eq!(csv_learning(&pa.csv()), csv_learning(&pb.csv()));
    assert_eq!(read_progress(&pa.csv()).len(), 2);
    for f in ["approach.f32.safetensors", "approach.int8.safetensors", "README.md", "approach_learning_curve.svg"] {
        assert!(pa.models.join(f).exists(), "{f} missing");
    }
    let card = std::fs::read_to_string(pa.models.join("README.md")).unwrap();
    assert!(card.contains("| iterations | 2 |"), "{card}");
    // Export from the checkpoint alone gives the same weights.
    let before = std::fs::read(pa.models.join("approach.f32.safetensors")).unwrap();
    scoop_sim::training::train::export_from_checkpoint::<Approach>(&pa).unwrap();
    let m0 = Model::from_bytes(&before).unwrap();
    let m1 = Model::load(pa.models.join("approach.f32.safetensors")).unwrap();
    assert_eq!(m0.weights, m1.weights);
}

#[test]
fn scoop_toss_trains_exports_and_keeps_the_approach_card() {
    let tmp = tempfile::tempdir().unwrap();
    let models = tmp.path().to_path_buf();
    let pa = RunPaths { dir: models.join("checkpoints/approach"), models: models.clone() };
    let ps = RunPaths { dir: models.join("checkpoints/scoop_toss"), models: models.clone() };
    train::<Approach>(&tiny(), &pa, &drive(1, false)).unwrap();
    let settings = RunSettings { in_scoop_fraction: 0.5, curriculum_start: None, ..tiny() };
    let t = train::<ScoopToss>(&settings, &ps, &drive(1, false)).unwrap();
    assert_eq!(t.iteration(), 1);
    assert_eq!(t.env().task().options.in_scoop_fraction, 0.5);
    assert_eq!(t.env().task().options.curriculum.radius_step, 0.5, "--curriculum-step overrides the paper's");
    let m = Model::load(models.join("scoop_toss.f32.safetensors")).unwrap();
    assert_eq!(m.meta.role, Role::ScoopToss);
    PolicyNetwork::new(&Model::load(models.join("scoop_toss.int8.safetensors")).unwrap(), Role::ScoopToss).unwrap();
    let card = std::fs::read_to_string(models.join("README.md")).unwrap();
    assert!(card.contains("## approach (") && card.contains("## scoop_toss ("), "{card}");
    assert!(card.contains("scoop_toss_learning_curve.svg") && models.join("scoop_toss_learning_curve.svg").exists());
    // The meta-policy over these two experts: refuses without them, then
    // trains, and the three files form a hierarchy the runtime loads.
    let pm = RunPaths { dir: models.join("checkpoints/meta"), models: models.clone() };
    let missing = RunSettings { experts: Some(models.join("nowhere")), ..tiny() };
    let err = train::<Meta>(&missing, &pm, &drive(1, false)).err().unwrap();
    assert!(matches!(err, scoop_sim::Error::Model { .. }), "{err:?}");
    let err = err.to_string();
    assert!(err.contains("approach.int8.safetensors") && err.contains("train and export the experts"), "{err}");
    let _ = std::fs::remove_dir_all(&pm.dir);
    let meta_settings = RunSettings { experts: Some(models.clone()), ..tiny() };
    let mut t = train::<Meta>(&meta_settings, &pm, &drive(1, false)).unwrap();
    assert_eq!(t.env().act_dim(), 2);
    t.iterate();
    let c = t.env_mut().take_stats();
    assert_eq!(c.steps, 4 * 8);
    assert!(c.scoop_toss_share().is_some());
    let h = scoop_toss::policy::HierarchicalPolicy::load_dir(&models, scoop_toss::policy::Precision::Int8);
    assert!(h.is_ok(), "{:?}", h.err());
    assert!(std::fs::read_to_string(models.join("README.md")).unwrap().contains("## meta ("));
    // run.json keeps the experts it started over; an export names them even
    // after the expert files change.
    let recorded = scoop_sim::training::settings::load_settings(&pm).unwrap().experts_provenance.unwrap();
    let approach_hash = Model::load(models.join("approach.int8.safetensors")).unwrap().content_hash().unwrap();
    assert!(recorded.contains(&approach_hash), "{recorded}");
    // One more approach iteration: new expert files.
    let before = std::fs::read(models.join("approach.int8.safetensors")).unwrap();
    train::<Approach>(&tiny(), &pa, &drive(3, true)).unwrap();
    assert_ne!(std::fs::read(models.join("approach.int8.safetensors")).unwrap(), before);
    scoop_sim::training::train::export_from_checkpoint::<Meta>(&pm).unwrap();
    let prov = Model::load(models.join("meta.f32.safetensors")).unwrap().meta.provenance;
    assert!(prov.contains(&recorded), "{prov}");
    // Resumed over the changed files, the run says so and records them.
    train::<Meta>(&meta_settings, &pm, &drive(2, true)).unwrap();
    let saved = scoop_sim::training::settings::load_settings(&pm).unwrap();
    assert!(saved.changes.last().unwrap().starts_with("iteration 1: experts now"), "{:?}", saved.changes);
    assert_ne!(saved.experts_provenance.unwrap(), recorded);
    // STI: approach fine-tuning from the scoop_toss expert's states. The
    // source is copied beside the checkpoint, every world starts in a state
    // of the buffer, and a resume rebuilds the same buffer.
    let pf = RunPaths { dir: models.join("checkpoints/approach_sti"), models: models.join("sti_out") };
    let sti = RunSettings {
        sti_from: Some(models.join("scoop_toss.f32.safetensors")),
        sti_states: Some(16),
        warm_start: Some(models.join("approach.f32.safetensors")),
        ..tiny()
    };
    let t = train::<Approach>(&sti, &pf, &drive(1, false)).unwrap();
    let buf = t.env().sti().expect("STI buffer").clone();
    assert_eq!(buf.states.len(), 16);
    assert!(buf.source.starts_with("scoop_toss "), "{}", buf.source);
    assert!(pf.dir.join("sti_source.f32.safetensors").exists());
    let cfg = Approach::new(ApproachOptions::default()).scene();
    let starts = scoop_sim::physics::world::StartStates::sti(std::sync::Arc::new(buf.clone()));
    for seed in [3, 77] {
        let w = scoop_sim::World::with_starts(cfg.clone(), starts.clone(), seed);
        let Some(scoop_sim::starts::sti::StiStart::Robot(want)) = buf.pick(seed) else { panic!("a robot state") };
        assert_eq!(w.robot_snapshot().bodies, want.bodies, "the world starts in the buffer's state");
        let mut again = scoop_sim::World::new(scoop_sim::SceneConfig::default(), 0);
        again.set_config(cfg.clone());
        again.set_starts(starts.clone());
        again.reset(seed);
        assert_eq!(again.robot_snapshot().bodies, want.bodies, "reset applies it too");
    }
    let resumed = train::<Approach>(&sti, &pf, &drive(2, true)).unwrap();
    assert_eq!(resumed.env().sti().unwrap(), &buf);
    // Re-exporting the approach leaves the scoop_toss section alone.
    scoop_sim::training::train::export_from_checkpoint::<Approach>(&pa).unwrap();
    let again = std::fs::read_to_string(models.join("README.md")).unwrap();
    assert_eq!(again.matches("## scoop_toss (").count(), 1);
    assert_eq!(again.matches("## approach (").count(), 1);
    // And writes the same card again (no blank lines piling up at the end).
    scoop_sim::training::train::export_from_checkpoint::<Approach>(&pa).unwrap();
    assert_eq!(std::fs::read_to_string(models.join("README.md")).unwrap(), again);
    assert!(again.ends_with("-->\n"), "{:?}", &again[again.len() - 20..]);
}

#[test]
fn exported_actor_on_raw_observations_equals_the_trainer_on_scaled_ones() {
    let mut t = Trainer::new(env(2), tiny().ppo(1)).unwrap();
    t.iterate();
    let tmp = tempfile::tempdir().unwrap();
    let scales = t.env().scales().clone();
    let (f, q) = export_models(Role::Approach, &t.actor_dense(), &scales, "test", tmp.path()).unwrap();
    let mut net = PolicyNetwork::new(&Model::load(&f).unwrap(), Role::Approach).unwrap();
    let mut net8 = PolicyNetwork::new(&Model::load(&q).unwrap(), Role::Approach).unwrap();
    // Raw observations from the worlds.
    let raws: Vec<Observation> = t
        .env()
        .vec_env()
        .worlds()
        .iter()
        .map(|w| {
            let b = w.trunk_pose().inverse_transform_point(rapier3d::prelude::Vec3::from(w.object_position(0)));
            scoop_toss::observation::build_observation(&w.robot_state(), &[0.3; NUM_JOINTS], &b.to_array())
        })
        .collect();
    for raw in &raws {
        let mut scaled = vec![0.0; OBS_DIM];
        t.env().scale_into(raw, &mut scaled);
        let want = t.act_mean(&scaled, 1);
        let mut got = [0.0; NUM_JOINTS];
        net.run(raw, &mut got);
        let mut got8 = [0.0; NUM_JOINTS];
        net8.run(raw, &mut got8);
        for j in 0..NUM_JOINTS {
            assert!((got[j] - want[j]).abs() < 1e-4 * (1.0 + want[j].abs()), "{j}: {} vs {}", got[j], want[j]);
            assert!((got8[j] - want[j]).abs() < 0.1 * (1.0 + want[j].abs()), "int8 {j}: {} vs {}", got8[j], want[j]);
        }
    }
}

#[test]
fn a_resumed_run_can_lower_the_entropy_bonus_and_records_it() {
    let tmp = tempfile::tempdir().unwrap();
    let p = RunPaths { dir: tmp.path().join("ckpt"), models: tmp.path().to_path_buf() };
    train::<Approach>(&tiny(), &p, &drive(1, false)).unwrap();
    let fresh = Drive { set_entropy_coef: Some(0.001), ..drive(1, false) };
    assert!(train::<Approach>(&tiny(), &RunPaths { dir: tmp.path().join("other"), ..p.clone() }, &fresh).is_err());
    let d = Drive { set_entropy_coef: Some(0.001), ..drive(2, true) };
    let t = train::<Approach>(&tiny(), &p, &d).unwrap();
    assert_eq!(t.config().entropy_coef, 0.001);
    let saved = scoop_sim::training::settings::load_settings(&p).unwrap();
    assert_eq!(saved.entropy_coef, 0.001);
    assert_eq!(saved.changes, vec!["iteration 1: entropy coef 0.01 -> 0.001".to_string()]);
    let m = Model::load(p.models.join("approach.f32.safetensors")).unwrap();
    assert!(m.meta.provenance.contains("changed on resume: iteration 1: entropy coef 0.01 -> 0.001"));
}

#[test]
fn a_resumed_run_can_change_its_fall_penalty() {
    let tmp = tempfile::tempdir().unwrap();
    let p = RunPaths { dir: tmp.path().join("ckpt"), models: tmp.path().to_path_buf() };
    let s = RunSettings { fall_penalty: -50.0, ..tiny() };
    assert!(train::<Approach>(&s, &p, &Drive { set_fall_penalty: Some(-1.0), ..drive(1, false) }).is_err());
    assert!(!p.settings().exists(), "a refused start writes nothing");
    let rear = |f| RunSettings { rear_fraction: f, ..tiny() };
    let other = RunPaths { dir: tmp.path().join("other"), ..p.clone() };
    assert!(train::<Approach>(&rear(1.5), &other, &drive(1, false)).is_err(), "a fraction");
    assert!(train::<ScoopToss>(&rear(0.3), &other, &drive(1, false)).is_err(), "approach only");
    train::<Approach>(&s, &p, &drive(1, false)).unwrap();
    let t = train::<Approach>(&s, &p, &Drive { set_fall_penalty: Some(-150.0), ..drive(2, true) }).unwrap();
    assert_eq!(t.env().task().options.fall_penalty, -150.0);
    let saved = scoop_sim::training::settings::load_settings(&p).unwrap();
    assert_eq!(saved.fall_penalty, -150.0);
    assert_eq!(saved.changes, vec!["iteration 1: fall penalty -50 -> -150".to_string()]);
    // A later plain resume keeps it (through run.json).
    let t = train::<Approach>(&s, &p, &drive(3, true)).unwrap();
    assert_eq!(t.env().task().options.fall_penalty, -150.0);
    // A change outside the settings is recorded as said.
    let d = Drive { record_change: Some("scoop mounted lower".into()), ..drive(3, true) };
    train::<Approach>(&s, &p, &d).unwrap();
    let saved = scoop_sim::training::settings::load_settings(&p).unwrap();
    assert_eq!(saved.changes.last().unwrap(), "iteration 3: scoop mounted lower");
}

#[test]
fn a_resumed_scoop_toss_run_can_change_its_curriculum() {
    let tmp = tempfile::tempdir().unwrap();
    let p = RunPaths { dir: tmp.path().join("ckpt"), models: tmp.path().to_path_buf() };
    let s = RunSettings { curriculum_start: None, curriculum_step: None, curriculum_episodes: None, ..tiny() };
    train::<ScoopToss>(&s, &p, &drive(1, false)).unwrap();
    let d = Drive { set_curriculum_episodes: Some(500), set_curriculum_level: Some(3), ..drive(2, true) };
    let t = train::<ScoopToss>(&s, &p, &d).unwrap();
    assert_eq!(t.env().task().level, 3);
    assert_eq!(t.env().task().options.curriculum.min_episodes, 500);
    let saved = scoop_sim::training::settings::load_settings(&p).unwrap();
    assert_eq!(saved.curriculum_episodes, Some(500));
    assert_eq!(saved.changes.len(), 2, "{:?}", saved.changes);
    // The next resume keeps both (the level through the checkpoint, the
    // pool through run.json).
    let t = train::<ScoopToss>(&s, &p, &drive(3, true)).unwrap();
    assert_eq!((t.env().task().level, t.env().task().options.curriculum.min_episodes), (3, 500));
    // Export reads the same task from the checkpoint without building worlds.
    let saved_settings = scoop_sim::training::settings::load_settings(&p).unwrap();
    let (run, task) = scoop_sim::training::train::read_checkpoint::<ScoopToss>(&saved_settings, &p).unwrap();
    assert_eq!((run.state.iteration, task.level, task.options.curriculum.min_episodes), (3, 3, 500));
    assert_eq!(&run.state, t.state());
    std::fs::write(p.checkpoint(), b"not a checkpoint").unwrap();
    assert!(scoop_sim::training::train::read_checkpoint::<ScoopToss>(&saved_settings, &p).is_err());
    let bad = Drive { set_curriculum_level: Some(99), ..drive(4, true) };
    assert!(train::<ScoopToss>(&s, &p, &bad).is_err());
    assert!(train::<Approach>(&tiny(), &RunPaths { dir: tmp.path().join("a"), ..p.clone() }, &drive(1, false)).is_ok());
}

#[test]
fn scoop_toss_demonstration_options_reach_the_task_the_log_and_a_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let ps = RunPaths { dir: tmp.path().join("checkpoints/scoop_toss"), models: tmp.path().to_path_buf() };
    let settings = RunSettings {
        curriculum_start: None,
        ground_scoop_fraction: 0.75,
        load_time_limit: Some(2.0),
        retain: Some(1.0),
        load_limit_terminal: true,
        backplay_threshold: Some(0.5),
        backplay_episodes: Some(4),
        backplay_step: Some(3),
        critic_warmup: Some(1),
        imitation_coef: Some(0.5),
        ..tiny()
    };
    let t = train::<ScoopToss>(&settings, &ps, &drive(2, false)).unwrap();
    let task = t.env().task();
    let o = task.options;
    assert_eq!((o.curriculum.time_limit_start, o.retain, o.load_limit_terminal), (2.0, 1.0, true));
    let b = o.backplay.expect("backplay on");
    assert_eq!((b.threshold, b.min_episodes, b.step), (0.5, 4, 3));
    assert!(task.demo_first <= scoop_sim::tasks::scripted::DEMO_STATES - 3);
    // The log has the start-kind columns, filled.
    let rows = read_progress(&ps.csv());
    let last = rows.last().expect("rows");
    assert_eq!(last.load_time_limit_s, 2.0);
    assert!(last.demo_first_state.is_some());
    // Resumed, the options come from run.json.
    let r = train::<ScoopToss>(&tiny(), &ps, &drive(3, true)).unwrap();
    assert_eq!(r.env().task().options, o);
}

/// A training run exports into `runs/train/<checkpoint directory name>`
/// unless told otherwise: a fine-tune never rewrites the shipped models.
#[test]
fn a_run_exports_outside_the_shipped_models_unless_asked() {
    use clap::Parser;
    #[derive(Parser)]
    struct Cmd {
        #[command(flatten)]
        train: scoop_sim::training::train::TrainCli,
    }
    let paths = |args: &[&str]| Cmd::parse_from(std::iter::once("train").chain(args.iter().copied())).train.paths();
    let p = paths(&["scoop_toss"]);
    assert_eq!((p.dir, p.models), ("models/checkpoints/scoop_toss".into(), "runs/train/scoop_toss".into()));
    let p = paths(&["approach", "--dir", "models/checkpoints/approach_dr"]);
    assert_eq!(p.models, std::path::PathBuf::from("runs/train/approach_dr"));
    assert_eq!(paths(&["meta", "--models", "models"]).models, std::path::PathBuf::from("models"));
}

/// The run directories the repository keeps, `models/checkpoints/*`.
fn committed_runs() -> Vec<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/checkpoints");
    std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).collect()
}

/// Every training log the repository keeps reads back whole, older column
/// sets included (the card reads a warm start's log for its cost).
#[test]
fn every_committed_training_log_reads() {
    let mut logs = 0;
    for run in committed_runs() {
        let csv = run.join("progress.csv");
        let Ok(text) = std::fs::read_to_string(&csv) else { continue };
        let lines = text.lines().skip(1).filter(|l| !l.is_empty()).count();
        let rows = read_progress(&csv);
        assert_eq!(rows.len(), lines, "{}", csv.display());
        assert!(rows.windows(2).all(|w| w[0].iteration < w[1].iteration), "{}", csv.display());
        logs += 1;
    }
    assert!(logs >= 5, "found {logs} logs under models/checkpoints");
}

/// Every checkpoint the repository keeps still loads (the README's resume
/// commands depend on it), those written before the PPO config gained
/// fields included.
#[test]
fn every_committed_checkpoint_loads() {
    let mut found = 0;
    for run in committed_runs() {
        let path = run.join("checkpoint.bin");
        if !path.exists() {
            continue;
        }
        let run = scoop_ppo::SavedRun::read(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(run.state.iteration > 0, "{}", path.display());
        found += 1;
    }
    assert!(found >= 3, "found {found} checkpoints under models/checkpoints");
}

/// Checkpoints are written as version 2; a version-1 file of the same
/// layout still loads (those written 2026-12-15 to 2026-12-20), another
/// version is refused by name.
#[test]
fn checkpoint_versions_one_and_two_load_others_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let p = RunPaths { dir: tmp.path().join("ckpt"), models: tmp.path().join("out") };
    train::<Approach>(&tiny(), &p, &drive(1, false)).unwrap();
    let bytes = std::fs::read(p.checkpoint()).unwrap();
    let at = scoop_ppo::checkpoint::MAGIC.len();
    assert_eq!(bytes[at], 2, "the version follows the magic");
    let with_version = |v: u8| {
        let mut b = bytes.clone();
        b[at] = v;
        let f = tmp.path().join(format!("v{v}.bin"));
        std::fs::write(&f, b).unwrap();
        scoop_ppo::SavedRun::read(&f)
    };
    assert_eq!(with_version(1).unwrap().state, scoop_ppo::SavedRun::read(p.checkpoint()).unwrap().state);
    let Err(err) = with_version(3) else { panic!("version 3 is refused") };
    let err = err.to_string();
    assert!(err.contains("version 3"), "{err}");
}

/// A deferred target is not the target while another object is left, and
/// is again once its time is up.
#[test]
fn a_deferred_target_gives_way_to_the_next_nearest() {
    let mut w = scoop_sim::World::new(scoop_sim::physics::config::collect_scene(3), 4);
    let first = w.target().expect("a target");
    w.defer_target(first, 5);
    let still = [0.0f32; scoop_toss::robot::NUM_JOINTS];
    w.step(&still);
    let other = w.target().expect("another target");
    assert_ne!(other, first);
    for _ in 0..5 {
        w.step(&still);
    }
    assert_eq!(w.target(), Some(first), "back once the deferral is over");
}
