//! The `scoop-model` command line: the happy path and the refusals.

use std::process::Command;

fn scoop_model(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_scoop-model")).args(args).output().expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn init_quantize_inspect() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("meta.f32.safetensors");
    let q = dir.path().join("meta.int8.safetensors");
    let (f, q) = (f.to_str().unwrap(), q.to_str().unwrap());
    let (rc, out, err) = scoop_model(&["init", f, "--role", "meta", "--seed", "4"]);
    assert_eq!(rc, 0, "{err}");
    assert!(out.contains("untrained meta network"));
    let (rc, out, err) = scoop_model(&["quantize", f, q, "--samples", "200"]);
    assert_eq!(rc, 0, "{err}");
    assert!(out.contains("max abs error") && out.contains("200 synthetic observations"), "{out}");
    let (rc, out, _) = scoop_model(&["inspect", q]);
    assert_eq!(rc, 0);
    assert!(out.contains("precision:   int8") && out.contains("compatible:  yes"), "{out}");
    assert!(out.contains("weights [1, 1, 1, 1]"), "{out}");
    // Named digits: two for the inputs of layers 0 and 2, two for layer 2's
    // weights; a layer the network does not have is refused.
    let (rc, _, err) = scoop_model(&["quantize", f, q, "--two-digit-inputs", "0,2", "--two-digit-weights", "2"]);
    assert_eq!(rc, 0, "{err}");
    let (rc, out, _) = scoop_model(&["inspect", q]);
    assert_eq!(rc, 0);
    assert!(out.contains("inputs [2, 1, 2, 1], weights [1, 1, 2, 1]"), "{out}");
    let (rc, _, err) = scoop_model(&["quantize", f, q, "--two-digit-weights", "7"]);
    assert_eq!(rc, 1);
    assert!(err.contains("layer 7"), "{err}");
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":").unwrap();
    let (rc, _, err) = scoop_model(&["inspect", junk.to_str().unwrap()]);
    assert_eq!(rc, 1);
    assert!(err.contains("junk.safetensors") && err.contains("not a valid safetensors file"), "{err}");
    let (rc, _, err) = scoop_model(&["inspect", "/nonexistent/model.safetensors"]);
    assert_eq!(rc, 1);
    assert!(err.contains("/nonexistent/model.safetensors"), "{err}");
    let (rc, _, err) = scoop_model(&["init", "x.safetensors", "--role", "critic"]);
    assert_eq!(rc, 2, "clap usage error");
    assert!(err.contains("critic"), "{err}");
}
