//! Shared helpers of tests/bag_storage.rs: fixture paths, the test Python (`rosbags`), scratch
//! folders, and the message structs the fixture bags hold (the crate's own, whose layout
//! tests/msg_definitions.rs checks against the Jazzy definitions).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(name: &str) -> PathBuf {
    repo().join("tests/fixtures/bags").join(name)
}

const SETUP: &str = "run `bash scripts/setup-python.sh` (creates .venv with rosbags, Pinocchio and \
                     example-robot-data), or point LDM_PYTHON at a python that has rosbags 0.11";

/// `LDM_PYTHON`, else `.venv/bin/python` of the repository. The test FAILS (is not skipped)
/// with the set-up command when it is missing or lacks rosbags.
pub fn python() -> PathBuf {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let py = std::env::var_os("LDM_PYTHON").map(PathBuf::from).unwrap_or_else(|| repo().join(".venv/bin/python"));
        let ok = Command::new(&py).args(["-c", "import rosbags"]).status().map(|s| s.success()).unwrap_or(false);
        assert!(ok, "no python with rosbags at {}: {SETUP}", py.display());
        py
    })
    .clone()
}

/// Runs `code` with the test python, `args` after it, and parses its stdout as JSON.
pub fn python_json(code: &str, args: &[&Path]) -> serde_json::Value {
    let out = Command::new(python()).arg("-c").arg(code).args(args).output().expect("run the test python");
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("python printed JSON")
}

/// A fresh scratch folder (removed first).
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ldm_bag_tests_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The message structs of the crate (checked field by field in tests/msg_definitions.rs).
pub use link_distance_monitor::msgs::{JointState, TFMessage};
