//! Shared helpers of tests/bag_storage.rs: fixture paths, the test Python (`rosbags`), scratch
//! folders, and minimal serde structs of the ROS messages in the fixture bags (kept local so the
//! storage tests do not depend on src/msgs; field order = the .msg order, as CDR needs).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
/// `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}
/// `sensor_msgs/msg/JointState`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
