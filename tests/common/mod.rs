//! What the process tests share: untrained model files for a controller.

use std::path::Path;
use std::process::Command;

/// Writes seeded untrained meta, approach and scoop_toss f32 files into
/// `dir` (`scoop-model init`).
pub fn models(dir: &Path) {
    for role in ["meta", "approach", "scoop-toss"] {
        let f = dir.join(format!("{}.f32.safetensors", role.replace('-', "_")));
        let ok = Command::new(env!("CARGO_BIN_EXE_scoop-model"))
            .arg("init")
            .arg(&f)
            .args(["--role", role, "--seed", "3"])
            .output()
            .unwrap();
        assert!(ok.status.success());
    }
}
