//! The Python robot side (`clients/python`, on the official iceoryx2
//! bindings, written from the peer contract) pairs with the real
//! controller process: handshake, every state answered, targets within the
//! limits, a silent link damped and the robot stood up again.
//!
//! Needs a Python with the `iceoryx2` package: `SCOOP_PYTHON`, else
//! `clients/python/.venv/bin/python` (`.ci/run` makes it). Without one the
//! test says so and passes, unless `SCOOP_REQUIRE_PYTHON_PEER` is set (CI
//! sets it), where it fails.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CONTROLLER: &str = env!("CARGO_BIN_EXE_scoop-controller");
const CLIENT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/python");

/// A Python that imports iceoryx2, if there is one.
fn python() -> Option<PathBuf> {
    let candidates =
        [std::env::var_os("SCOOP_PYTHON").map(PathBuf::from), Some(Path::new(CLIENT).join(".venv/bin/python"))];
    candidates
        .into_iter()
        .flatten()
        .find(|p| Command::new(p).args(["-c", "import iceoryx2"]).output().is_ok_and(|o| o.status.success()))
}

#[test]
fn the_python_robot_side_pairs_with_the_controller() {
    let Some(py) = python() else {
        assert!(
            std::env::var_os("SCOOP_REQUIRE_PYTHON_PEER").is_none(),
            "no Python with the iceoryx2 package (SCOOP_PYTHON or clients/python/.venv)"
        );
        eprintln!("skipped: no Python with the iceoryx2 package (see clients/python/README.md)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    common::models(dir.path());
    let prefix = format!("scooptest/{}-python", std::process::id());
    let mut controller = Command::new(CONTROLLER)
        .args(["run", "--precision", "f32", "--print-every", "0", "--prefix", &prefix, "--models"])
        .arg(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut robot = Command::new(&py)
        .arg(Path::new(CLIENT).join("examples/standin_robot.py"))
        .args(["--prefix", &prefix, "--ticks", "400"])
        .env("PYTHONPATH", CLIENT)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while robot.try_wait().unwrap().is_none() && start.elapsed() < Duration::from_secs(90) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = robot.kill();
    let out = robot.wait_with_output().unwrap();
    let _ = controller.kill();
    let _ = controller.wait();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "python robot side failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("controller ready (telemetry sequence 0"), "{stdout}");
    assert!(stdout.contains("answered 400, unanswered 0, targets outside the limits 0"), "{stdout}");
    assert!(stdout.contains("stand-up -> auto -> damping -> stand-up -> auto"), "{stdout}");
}
