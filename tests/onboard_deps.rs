//! The onboard library (`default-features = false`) carries no command-line,
//! terminal or plotting dependencies: those belong to the binaries (the
//! `cli` feature) and the charts (`plot`).

#[test]
fn the_library_without_default_features_depends_on_no_cli_crate() {
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "-p", "scoop-toss", "--no-default-features", "-e", "normal", "--prefix", "none"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(out.status.success(), "cargo tree: {}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8_lossy(&out.stdout);
    assert!(tree.lines().any(|l| l.starts_with("iceoryx2 ")), "the tree lists the runtime's crates:\n{tree}");
    for banned in ["clap ", "crossterm ", "criterion "] {
        assert!(!tree.lines().any(|l| l.starts_with(banned)), "{banned}in the onboard library's tree:\n{tree}");
    }
}
