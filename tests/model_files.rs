//! Model files: round trips, rsl_rl import, and one test per malformed case.

use std::collections::HashMap;

use safetensors::SafeTensors;
use safetensors::tensor::{Dtype, TensorView};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::mlp::int8::QuantizedMlp;
use scoop_toss::model::{Model, ModelError, ModelMeta, Role, Weights, content_hash, rsl_rl};
use scoop_toss::observation::{Observation, RobotState, build_observation};
use scoop_toss::policy::{HierarchicalPolicy, PolicyNetwork, Selection};

const EXPERT: [usize; 5] = [49, 256, 128, 64, 12];

fn f32_model(role: Role, seed: u64) -> Model {
    let dims = [49, 256, 128, 64, role.out_dim()];
    Model { meta: ModelMeta::contract(role, "test"), weights: Weights::F32(DenseMlp::random(&dims, seed)) }
}

fn obs() -> Observation {
    build_observation(&RobotState::standing(), &[0.1; 12], &[1.0, 0.5, -0.3])
}

fn run(model: &Model) -> Vec<f32> {
    let mut net = PolicyNetwork::new(model, model.meta.role).unwrap();
    let mut out = vec![0.0; model.meta.role.out_dim()];
    net.run(&obs(), &mut out);
    out
}

#[test]
fn f32_round_trip_gives_identical_outputs() {
    let m = f32_model(Role::Approach, 1);
    let back = Model::from_bytes(&m.to_bytes().unwrap()).unwrap();
    assert_eq!(back, m);
    assert_eq!(run(&back), run(&m));
}

#[test]
fn the_same_model_always_gives_the_same_bytes() {
    // The metadata is a HashMap: without sorting, its order (and so the
    // file) changed from one write to the next.
    let m = f32_model(Role::Meta, 4);
    let first = m.to_bytes().unwrap();
    for _ in 0..8 {
        assert_eq!(m.to_bytes().unwrap(), first);
    }
    let n = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
    assert_eq!(n % 8, 0, "header padded to 8 bytes");
    let header = std::str::from_utf8(&first[8..8 + n]).unwrap();
    let keys: Vec<usize> =
        ["\"action_scale\"", "\"content_hash\"", "\"role\""].iter().map(|k| header.find(k).unwrap()).collect();
    assert!(keys.windows(2).all(|w| w[0] < w[1]), "metadata keys sorted: {header}");
    assert_eq!(Model::from_bytes(&first).unwrap(), m);
}

#[test]
fn int8_round_trip_and_save_load() {
    let Weights::F32(net) = f32_model(Role::ScoopToss, 2).weights else { unreachable!() };
    let m =
        Model { meta: ModelMeta::contract(Role::ScoopToss, "q"), weights: Weights::Int8(QuantizedMlp::quantize(&net)) };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.int8.safetensors");
    m.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back, m);
    assert_eq!(run(&back), run(&m));
    assert!(m.content_hash().unwrap().starts_with("sha256:"));
}

/// Which layers' inputs get two digits is part of an int8 file; a file
/// written before it was (no `input_digits`) keeps the first layer's two
/// digits and one elsewhere; a bad list is refused by name.
#[test]
fn int8_input_digits_are_stored_and_default_for_older_files() {
    let Weights::F32(net) = f32_model(Role::ScoopToss, 4).weights else { unreachable!() };
    let mut q = QuantizedMlp::quantize(&net);
    q.layers[2].two_digit_input = true;
    let m = Model { meta: ModelMeta::contract(Role::ScoopToss, "q"), weights: Weights::Int8(q) };
    let back = Model::from_bytes(&m.to_bytes().unwrap()).unwrap();
    assert_eq!(back, m);
    let (mut md, tensors) = parts(&m);
    assert_eq!(md.get("input_digits").map(String::as_str), Some("[2,1,2,1]"));
    md.remove("input_digits");
    let old = Model::from_bytes(&craft(&md, &tensors, true)).unwrap();
    let Weights::Int8(o) = &old.weights else { unreachable!() };
    let digits: Vec<bool> = o.layers.iter().map(|l| l.two_digit_input).collect();
    assert_eq!(digits, [true, false, false, false]);
    for bad in ["[2,1,3,1]", "[2,1]", "two"] {
        md.insert("input_digits".into(), bad.into());
        let err = Model::from_bytes(&craft(&md, &tensors, true)).unwrap_err();
        assert!(matches!(&err, ModelError::BadMetadata { key: "input_digits", .. }), "{bad}: {err}");
    }
}

/// A second weight digit is part of an int8 file (`weight_digits` and a
/// `weight_residual` tensor per such layer); a file with one digit
/// everywhere is written without the entry, and a list or tensor that do
/// not match are refused by name.
#[test]
fn int8_weight_digits_are_stored_and_checked() {
    let Weights::F32(net) = f32_model(Role::ScoopToss, 5).weights else { unreachable!() };
    let plain =
        Model { meta: ModelMeta::contract(Role::ScoopToss, "q"), weights: Weights::Int8(QuantizedMlp::quantize(&net)) };
    assert!(!parts(&plain).0.contains_key("weight_digits"));
    let mut q = QuantizedMlp::quantize(&net);
    q.layers[2].add_weight_residual(&net.layers[2]);
    let m = Model { meta: ModelMeta::contract(Role::ScoopToss, "q"), weights: Weights::Int8(q) };
    let back = Model::from_bytes(&m.to_bytes().unwrap()).unwrap();
    assert_eq!(back, m);
    let (mut md, tensors) = parts(&m);
    assert_eq!(md.get("weight_digits").map(String::as_str), Some("[1,1,2,1]"));
    // The residual tensor without the entry that says it is there.
    md.remove("weight_digits");
    let err = Model::from_bytes(&craft(&md, &tensors, true)).unwrap_err();
    assert!(matches!(&err, ModelError::UnexpectedTensor(n) if n == "layers.2.weight_residual"), "{err}");
    // The entry naming a layer whose tensor is missing.
    md.insert("weight_digits".into(), "[1,2,2,1]".into());
    let err = Model::from_bytes(&craft(&md, &tensors, true)).unwrap_err();
    assert!(matches!(&err, ModelError::MissingTensor(n) if n == "layers.1.weight_residual"), "{err}");
    for bad in ["[1,1,3,1]", "[1,2]", "two"] {
        md.insert("weight_digits".into(), bad.into());
        let err = Model::from_bytes(&craft(&md, &tensors, true)).unwrap_err();
        assert!(matches!(&err, ModelError::BadMetadata { key: "weight_digits", .. }), "{bad}: {err}");
    }
}

/// A directory with `approach_walk.*`: under the hand-over selector the
/// walk network runs while the target is far from the ready point, the
/// approach network near it; so under the meta-policy when it picks
/// approach; forced approach always runs approach.
#[test]
fn a_walk_network_walks_far_from_the_target_and_approach_arrives() {
    use scoop_toss::policy::Expert;
    let dir = tempfile::tempdir().unwrap();
    for (role, seed) in [(Role::Meta, 1), (Role::Approach, 2), (Role::ScoopToss, 3)] {
        f32_model(role, seed).save(dir.path().join(format!("{}.f32.safetensors", role.name()))).unwrap();
    }
    let plain = HierarchicalPolicy::load_dir(dir.path(), scoop_toss::policy::Precision::F32).unwrap();
    assert!(!plain.has_walk());
    let walk = f32_model(Role::Approach, 9);
    walk.save(dir.path().join(scoop_toss::policy::Precision::F32.walk_file_name())).unwrap();
    // A meta-policy that always picks approach: its output layer a bias.
    let mut meta = f32_model(Role::Meta, 1);
    if let Weights::F32(m) = &mut meta.weights {
        let out = m.layers.last_mut().unwrap();
        out.weight.fill(0.0);
        out.bias = vec![1.0, -1.0];
    }
    meta.save(dir.path().join("meta.f32.safetensors")).unwrap();
    let mut p = HierarchicalPolicy::load_dir(dir.path(), scoop_toss::policy::Precision::F32).unwrap();
    assert!(p.has_walk());
    let ready = scoop_toss::kinematics::ready_point();
    let at = |x: f32, y: f32| build_observation(&RobotState::standing(), &[0.1; 12], &[x, y, -0.3]);
    let net_on = |m: &Model, o: &Observation| {
        let mut n = PolicyNetwork::new(m, Role::Approach).unwrap();
        let mut out = [0.0; 12];
        n.run(o, &mut out);
        out
    };
    let approach = Model::load(dir.path().join("approach.f32.safetensors")).unwrap();
    let far = at(ready[0] + 1.0, ready[1]);
    let near = at(ready[0] + 0.2, ready[1]);
    let out = p.step(&far, Selection::Handover);
    assert_eq!((out.expert, out.action), (Expert::Approach, net_on(&walk, &far)), "far: the walk network");
    p.reset_handover();
    let out = p.step(&near, Selection::Handover);
    assert_eq!((out.expert, out.action), (Expert::Approach, net_on(&approach, &near)), "near: approach");
    let forced = p.step(&far, Selection::Forced(Expert::Approach));
    assert_eq!(forced.action, net_on(&approach, &far), "forced approach is approach");
    for (o, net, what) in [(&far, &walk, "far: the walk network"), (&near, &approach, "near: approach")] {
        let out = p.step(o, Selection::Meta);
        assert_eq!((out.expert, out.action), (Expert::Approach, net_on(net, o)), "meta's approach, {what}");
    }
}

#[test]
fn hierarchy_loads_a_directory_and_can_be_forced() {
    let dir = tempfile::tempdir().unwrap();
    for (role, seed) in [(Role::Meta, 1), (Role::Approach, 2), (Role::ScoopToss, 3)] {
        f32_model(role, seed).save(dir.path().join(format!("{}.f32.safetensors", role.name()))).unwrap();
    }
    let mut p = HierarchicalPolicy::load_dir(dir.path(), scoop_toss::policy::Precision::F32).unwrap();
    let out = p.step(&obs(), Selection::Meta);
    let logits = out.meta_logits.unwrap();
    assert_eq!(out.expert as u8, if logits[1] > logits[0] { 1 } else { 0 });
    assert!(out.is_finite());
    for e in [scoop_toss::policy::Expert::Approach, scoop_toss::policy::Expert::ScoopToss] {
        let forced = p.step(&obs(), Selection::Forced(e));
        assert_eq!(forced.expert, e);
        assert_eq!(forced.meta_logits, None);
    }
    // The two experts are different networks: forcing changes the action.
    let a = p.step(&obs(), Selection::Forced(scoop_toss::policy::Expert::Approach)).action;
    let s = p.step(&obs(), Selection::Forced(scoop_toss::policy::Expert::ScoopToss)).action;
    assert_ne!(a, s);
}

#[test]
fn the_start_ramp_scales_the_first_ticks_after_a_restart_only() {
    let m = [f32_model(Role::Meta, 1), f32_model(Role::Approach, 2), f32_model(Role::ScoopToss, 3)];
    let plain = || HierarchicalPolicy::new(&m[0], &m[1], &m[2]).unwrap();
    let approach = Selection::Forced(scoop_toss::policy::Expert::Approach);
    let full = plain().step(&obs(), approach).action;
    assert!(full.iter().any(|a| a.abs() > 1e-3), "a network that acts");
    let mut p = plain();
    p.set_start_ramp(Some(4));
    for restart in 0..2 {
        for k in 1..=6u32 {
            let out = p.step(&obs(), approach).action;
            let s = (k.min(4) as f32) / 4.0;
            for (a, f) in out.iter().zip(&full) {
                assert!((a - f * s).abs() < 1e-6, "restart {restart}, tick {k}: {a} against {}", f * s);
            }
        }
        // A hand-over reset (the joystick's scoop button) does not ramp
        // again; a restart (standing again) does.
        p.reset_handover();
        assert_eq!(p.step(&obs(), approach).action, full);
        p.restart();
    }
}

/// Writes a file with arbitrary metadata and tensors and a correct hash,
/// so each test breaks exactly one thing.
fn craft(md: &HashMap<String, String>, tensors: &[(String, Dtype, Vec<usize>, Vec<u8>)], fix_hash: bool) -> Vec<u8> {
    let views: Vec<(String, TensorView<'_>)> =
        tensors.iter().map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap())).collect();
    let mut md = md.clone();
    if fix_hash {
        let draft = safetensors::serialize(views.clone(), Some(md.clone())).unwrap();
        let st = SafeTensors::deserialize(&draft).unwrap();
        md.insert("content_hash".into(), content_hash(&md, &st));
    }
    safetensors::serialize(views, Some(md)).unwrap()
}

type Parts = (HashMap<String, String>, Vec<(String, Dtype, Vec<usize>, Vec<u8>)>);

/// A valid model taken apart into metadata and tensors.
fn parts(m: &Model) -> Parts {
    let bytes = m.to_bytes().unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
    let md = header.metadata().clone().unwrap();
    let tensors =
        st.tensors().into_iter().map(|(n, t)| (n, t.dtype(), t.shape().to_vec(), t.data().to_vec())).collect();
    (md, tensors)
}

fn load_modified(edit: impl FnOnce(&mut Parts)) -> ModelError {
    let mut p = parts(&f32_model(Role::Approach, 3));
    edit(&mut p);
    Model::from_bytes(&craft(&p.0, &p.1, true)).unwrap_err()
}

#[test]
fn truncated_file_is_refused() {
    let bytes = f32_model(Role::Approach, 1).to_bytes().unwrap();
    for cut in [0, 4, 8, 100, bytes.len() / 2, bytes.len() - 1] {
        let err = Model::from_bytes(&bytes[..cut]).unwrap_err();
        assert!(matches!(err, ModelError::Container(_)), "cut at {cut}: {err}");
    }
}

#[test]
fn garbage_is_refused() {
    let err = Model::from_bytes(b"definitely not a model file, just text").unwrap_err();
    assert!(matches!(err, ModelError::Container(_)), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let err = Model::load(dir.path().join("missing.safetensors")).unwrap_err();
    assert!(matches!(err, ModelError::Io { .. }) && err.to_string().contains("missing.safetensors"), "{err}");
}

#[test]
fn wrong_shape_is_refused() {
    let err = load_modified(|(_, t)| {
        let w = t.iter_mut().find(|x| x.0 == "layers.1.weight").unwrap();
        w.2 = vec![256, 128];
    });
    assert!(matches!(&err, ModelError::Shape { name, .. } if name == "layers.1.weight"), "{err}");
}

#[test]
fn dims_that_disagree_with_tensors_are_refused() {
    let err = load_modified(|(md, _)| {
        md.insert("dims".into(), "[49,256,128,32,12]".into());
    });
    assert!(matches!(&err, ModelError::Shape { name, .. } if name == "layers.2.weight"), "{err}");
}

#[test]
fn nan_weight_is_refused() {
    let err = load_modified(|(_, t)| {
        let w = t.iter_mut().find(|x| x.0 == "layers.2.weight").unwrap();
        w.3[40..44].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    assert!(matches!(&err, ModelError::BadValue { name, index: 10, .. } if name == "layers.2.weight"), "{err}");
}

#[test]
fn infinite_bias_is_refused() {
    let err = load_modified(|(_, t)| {
        let w = t.iter_mut().find(|x| x.0 == "layers.0.bias").unwrap();
        w.3[0..4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    });
    assert!(matches!(&err, ModelError::BadValue { name, index: 0, .. } if name == "layers.0.bias"), "{err}");
}

#[test]
fn unknown_version_is_refused() {
    let err = load_modified(|(md, _)| {
        md.insert("format_version".into(), "2".into());
    });
    assert!(matches!(&err, ModelError::UnsupportedVersion { found } if found == "2"), "{err}");
}

#[test]
fn foreign_safetensors_file_is_refused() {
    let err = load_modified(|(md, _)| {
        md.remove("format");
    });
    assert!(matches!(err, ModelError::UnknownFormat { found: None }), "{err}");
}

#[test]
fn hash_mismatch_is_refused() {
    let (md, mut t) = parts(&f32_model(Role::Approach, 3));
    t[0].3[7] ^= 0x01; // one flipped bit in a weight, hash left as it was
    let err = Model::from_bytes(&craft(&md, &t, false)).unwrap_err();
    assert!(matches!(err, ModelError::HashMismatch { .. }), "{err}");
    let mut md2 = md.clone();
    md2.insert("provenance".into(), "edited by hand".into());
    let (_, t) = parts(&f32_model(Role::Approach, 3));
    let err = Model::from_bytes(&craft(&md2, &t, false)).unwrap_err();
    assert!(matches!(err, ModelError::HashMismatch { .. }), "{err}");
}

#[test]
fn every_missing_metadata_entry_is_named() {
    for key in [
        "format_version",
        "content_hash",
        "role",
        "dims",
        "activation",
        "precision",
        "obs_scale",
        "obs_clip",
        "action_scale",
        "default_pose",
        "joint_order",
    ] {
        let (mut md, t) = parts(&f32_model(Role::Approach, 3));
        md.remove(key);
        let err = Model::from_bytes(&craft(&md, &t, key != "content_hash")).unwrap_err();
        assert!(matches!(err, ModelError::MissingMetadata(k) if k == key), "{key}: {err}");
    }
}

#[test]
fn bad_metadata_values_are_named() {
    for (key, value) in [
        ("role", "critic"),
        ("dims", "[49]"),
        ("dims", "not json"),
        ("activation", "relu"),
        ("precision", "f16"),
        ("obs_scale", "[1.0, 2.0]"),
        ("obs_clip", "-1"),
        ("action_scale", "0"),
        ("default_pose", "[0.0]"),
    ] {
        let err = load_modified(|(md, _)| {
            md.insert(key.into(), value.into());
        });
        assert!(matches!(&err, ModelError::BadMetadata { key: k, .. } if *k == key), "{key}={value}: {err}");
        assert!(err.to_string().contains(key));
    }
}

#[test]
fn missing_and_unexpected_tensors_are_named() {
    let err = load_modified(|(_, t)| t.retain(|x| x.0 != "layers.3.bias"));
    assert!(matches!(&err, ModelError::MissingTensor(n) if n == "layers.3.bias"), "{err}");
    let err = load_modified(|(_, t)| t.push(("critic.0.weight".into(), Dtype::F32, vec![1], vec![0; 4])));
    assert!(matches!(&err, ModelError::UnexpectedTensor(n) if n == "critic.0.weight"), "{err}");
}

#[test]
fn wrong_dtype_is_refused() {
    let err = load_modified(|(_, t)| {
        let w = t.iter_mut().find(|x| x.0 == "layers.0.bias").unwrap();
        w.1 = Dtype::I32;
    });
    assert!(matches!(&err, ModelError::Dtype { name, .. } if name == "layers.0.bias"), "{err}");
}

#[test]
fn int8_file_with_bad_scale_is_refused() {
    let Weights::F32(net) = f32_model(Role::Meta, 2).weights else { unreachable!() };
    let m = Model { meta: ModelMeta::contract(Role::Meta, "q"), weights: Weights::Int8(QuantizedMlp::quantize(&net)) };
    let (md, mut t) = parts(&m);
    let s = t.iter_mut().find(|x| x.0 == "layers.1.weight_scale").unwrap();
    s.3[8..12].copy_from_slice(&0.0f32.to_le_bytes());
    let err = Model::from_bytes(&craft(&md, &t, true)).unwrap_err();
    assert!(matches!(&err, ModelError::BadValue { name, index: 2, .. } if name == "layers.1.weight_scale"), "{err}");
}

#[test]
fn incompatible_models_are_refused_by_the_policy() {
    // A meta network in the approach slot.
    let err = PolicyNetwork::new(&f32_model(Role::Meta, 1), Role::Approach).unwrap_err();
    assert!(matches!(err, ModelError::Incompatible(_)), "{err}");
    // Another joint order.
    let mut m = f32_model(Role::Approach, 1);
    m.meta.joint_order.swap(0, 3);
    let err = PolicyNetwork::new(&Model::from_bytes(&m.to_bytes().unwrap()).unwrap(), Role::Approach).unwrap_err();
    assert!(err.to_string().contains("joint order"), "{err}");
    // Another default pose or action scale.
    let mut m = f32_model(Role::Approach, 1);
    m.meta.default_pose[2] = -1.4;
    assert!(PolicyNetwork::new(&m, Role::Approach).unwrap_err().to_string().contains("default pose"));
    let mut m = f32_model(Role::Approach, 1);
    m.meta.action_scale = 0.5;
    assert!(PolicyNetwork::new(&m, Role::Approach).unwrap_err().to_string().contains("action scale"));
    // An expert with the wrong input width.
    let m = Model {
        meta: ModelMeta::contract(Role::Approach, "x"),
        weights: Weights::F32(DenseMlp::random(&[48, 16, 12], 1)),
    };
    assert!(PolicyNetwork::new(&m, Role::Approach).unwrap_err().to_string().contains("dims"));
}

#[test]
fn random_corruption_never_panics_and_never_loads_wrong_weights() {
    let m = f32_model(Role::Meta, 4);
    let bytes = m.to_bytes().unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..3000 {
        let mut b = bytes.clone();
        match next() % 3 {
            0 => {
                let i = (next() as usize) % b.len();
                b[i] ^= 1 << (next() % 8);
            }
            1 => b.truncate((next() as usize) % b.len()),
            _ => {
                let i = (next() as usize) % 600.min(b.len()); // in or near the header
                b[i] = next() as u8;
            }
        }
        if let Ok(loaded) = Model::from_bytes(&b) {
            assert_eq!(loaded, m, "a corrupted file loaded as a different model");
        }
    }
}

/// An rsl_rl `ActorCritic` state dict: actor.{0,2,4,6}, critic, std.
fn rsl_rl_state_dict(net: &DenseMlp) -> Vec<u8> {
    let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    for (k, l) in net.layers.iter().enumerate() {
        tensors.push((format!("actor.{}.weight", 2 * k), Dtype::F32, vec![l.out_dim, l.in_dim], bytes(&l.weight)));
        tensors.push((format!("actor.{}.bias", 2 * k), Dtype::F32, vec![l.out_dim], bytes(&l.bias)));
    }
    tensors.push(("critic.0.weight".into(), Dtype::F32, vec![2, 49], bytes(&[0.5; 98])));
    tensors.push(("critic.0.bias".into(), Dtype::F32, vec![2], bytes(&[0.0; 2])));
    tensors.push(("std".into(), Dtype::F32, vec![12], bytes(&[1.0; 12])));
    craft(&HashMap::new(), &tensors, false)
}

#[test]
fn rsl_rl_actor_imports_and_runs_identically() {
    let net = DenseMlp::random(&EXPERT, 9);
    let m = rsl_rl::import_actor(&rsl_rl_state_dict(&net), Role::Approach, "isaac lab run 42").unwrap();
    let Weights::F32(imported) = &m.weights else { panic!("f32 expected") };
    assert_eq!(imported, &net);
    assert_eq!(m.meta.provenance, "isaac lab run 42");
    // Through our file format and kernels: the reference output.
    let back = Model::from_bytes(&m.to_bytes().unwrap()).unwrap();
    let got = run(&back);
    let mut input = [0.0; 49];
    back.meta.obs.apply(&obs(), &mut input);
    for (g, w) in got.iter().zip(net.forward_reference(&input)) {
        assert!((g - w).abs() <= 1e-5 * w.abs().max(1.0));
    }
}

#[test]
fn rsl_rl_import_refuses_what_it_cannot_run() {
    let only_critic = [("critic.0.bias".to_string(), Dtype::F32, vec![1], vec![0; 4])];
    let err = rsl_rl::import_actor(&craft(&HashMap::new(), &only_critic, false), Role::Approach, "").unwrap_err();
    assert!(matches!(&err, ModelError::MissingTensor(n) if n == "actor.0.weight"), "{err}");
    // A 48-input actor: not this robot's observation.
    let err = rsl_rl::import_actor(&rsl_rl_state_dict(&DenseMlp::random(&[48, 32, 12], 1)), Role::Approach, "");
    assert!(matches!(err, Err(ModelError::Incompatible(_))));
    // Layers that do not chain.
    let mut a = DenseMlp::random(&[49, 32, 12], 1);
    a.layers[1] = DenseMlp::random(&[31, 12], 1).layers.remove(0);
    let err = rsl_rl::import_actor(&rsl_rl_state_dict(&a), Role::Approach, "").unwrap_err();
    assert!(matches!(&err, ModelError::Shape { name, .. } if name == "actor.2.weight"), "{err}");
}
