//! The command line's errors: one line naming the subcommand and what is
//! wrong, exit status 1, nothing written.

use std::process::Command;

const SIM: &str = env!("CARGO_BIN_EXE_scoop-sim");

fn fails(args: &[&str], wanted: &[&str]) {
    let out = Command::new(SIM).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    for w in wanted {
        assert!(err.contains(w), "{args:?}: {err}");
    }
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn bad_input_is_one_clear_line_and_status_1() {
    let dir = tempfile::tempdir().unwrap();
    let gif = dir.path().join("x.gif");
    let gif = gif.to_str().unwrap();
    fails(&["render", "--object", "anvil", "--out", gif], &["scoop-sim render: ", "unknown object \"anvil\""]);
    fails(&["render", "--policy", "/nonexistent.safetensors", "--out", gif], &["/nonexistent.safetensors"]);
    let meta = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/handover/meta.f32.safetensors");
    fails(&["render", "--policy", meta, "--out", gif], &["render runs an expert"]);
    assert!(!std::path::Path::new(gif).exists());
    fails(&["mcap", "/nonexistent.rec", "/tmp/never.mcap"], &["scoop-sim mcap: /nonexistent.rec"]);
    fails(&["collect", "--models", "/nonexistent"], &["scoop-sim collect: ", "train and export the models first"]);
    fails(&["eval", "approach", "--model", "/nonexistent.f32.safetensors"], &["scoop-sim eval: "]);
}
