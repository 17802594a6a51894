//! `scoop-sim serve` paired with a controller process over iceoryx2 in
//! lockstep: the exchange works and equals the in-process run bit for bit.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use scoop_sim::physics::config::collect_scene;
use scoop_sim::serve::in_process;
use scoop_toss::controller::{Controller, ControllerConfig};
use scoop_toss::mlp::DenseMlp;
use scoop_toss::model::{Model, ModelMeta, Role, Weights};
use scoop_toss::policy::{HierarchicalPolicy, Precision};

const SIM: &str = env!("CARGO_BIN_EXE_scoop-sim");

fn models(dir: &Path) -> Vec<Model> {
    [Role::Meta, Role::Approach, Role::ScoopToss]
        .into_iter()
        .map(|role| {
            let net = DenseMlp::random(&role.dims(), role as u64 + 7);
            let m = Model { meta: ModelMeta::contract(role, "test: untrained"), weights: Weights::F32(net) };
            m.save(dir.join(Precision::F32.file_name(role))).unwrap();
            m
        })
        .collect()
}

fn parse(out: &str) -> Vec<(u32, String, String)> {
    // "episode 0: loaded 0/3 objects in 12.3 s (...), fingerprint 0123abcd..."
    out.lines()
        .filter(|l| l.starts_with("episode "))
        .map(|l| {
            let loaded = l.split("loaded ").nth(1).unwrap().split('/').next().unwrap().parse().unwrap();
            let secs = l.split(" in ").nth(1).unwrap().split(' ').next().unwrap().to_string();
            let fp = l.rsplit("fingerprint ").next().unwrap().trim().to_string();
            (loaded, secs, fp)
        })
        .collect()
}

#[test]
fn serve_pairs_with_a_controller_process_and_matches_in_process() {
    let dir = tempfile::tempdir().unwrap();
    let m = models(dir.path());
    let prefix = format!("scoopsimtest/{}", std::process::id());
    let mut controller = Command::new(SIM)
        .args(["controller", "--precision", "f32", "--prefix", &prefix, "--models"])
        .arg(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let serve = Command::new(SIM)
        .args([
            "serve",
            "--objects",
            "3",
            "--episodes",
            "2",
            "--seed",
            "5",
            "--give-up-after",
            "20",
            "--prefix",
            &prefix,
        ])
        .output()
        .unwrap();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(controller.id() as i32, libc::SIGTERM) };
    let _ = controller.wait();
    let out = String::from_utf8_lossy(&serve.stdout);
    assert!(serve.status.success(), "{out}\n{}", String::from_utf8_lossy(&serve.stderr));
    let over_ipc = parse(&out);
    assert_eq!(over_ipc.len(), 2, "{out}");

    let policy = HierarchicalPolicy::new(&m[0], &m[1], &m[2]).unwrap();
    let mut c = Controller::new(policy, ControllerConfig::default());
    let local = in_process(&collect_scene(3), 5, 2, &mut c);
    for (ipc, local) in over_ipc.iter().zip(&local) {
        assert_eq!(ipc.0, local.loaded);
        assert_eq!(ipc.1, format!("{:.1}", local.seconds));
        assert_eq!(ipc.2, format!("{:016x}", local.fingerprint), "lockstep over iceoryx2 == in-process, bit for bit");
        assert!(local.ticks > 10);
    }
}

#[test]
fn serve_without_a_controller_gives_up_with_a_clear_error() {
    let prefix = format!("scoopsimtest/{}-alone", std::process::id());
    let out = Command::new(SIM)
        .args(["serve", "--objects", "1", "--give-up-after", "0.5", "--prefix", &prefix])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no controller answered") && err.contains(&prefix), "{err}");
}

#[test]
fn collect_writes_its_first_episode_as_a_gif_without_changing_it() {
    let dir = tempfile::tempdir().unwrap();
    let m = models(dir.path());
    let gif = dir.path().join("episode.gif");
    let out = Command::new(SIM)
        .args(["collect", "--precision", "f32", "--objects", "2", "--episodes", "1", "--seed", "3", "--models"])
        .arg(dir.path())
        .arg("--gif")
        .arg(&gif)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&gif).expect("the GIF was written");
    assert!(bytes.starts_with(b"GIF89a") && bytes.len() > 1000, "{} bytes", bytes.len());
    let recorded = parse(&text);
    let policy = HierarchicalPolicy::new(&m[0], &m[1], &m[2]).unwrap();
    let mut c = Controller::new(policy, ControllerConfig::default());
    let local = in_process(&collect_scene(2), 3, 1, &mut c);
    assert_eq!(recorded[0].2, format!("{:016x}", local[0].fingerprint), "recording leaves the episode as it was");
}
