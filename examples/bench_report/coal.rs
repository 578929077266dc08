//! Coal, timed by its own Python bindings (`scripts/bench_coal.py`) on the same cases.

use super::*;

pub(crate) fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("LDM_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    venv.exists().then_some(venv)
}

pub(crate) fn write_cases_jsonl(cases: &[&Case], path: &Path) {
    let mut f = std::fs::File::create(path).expect("create cases file");
    for c in cases {
        let verts = |b: &ConvexPolyhedron| b.vertices().iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
        let pose = |p: &Isometry3<f64>| {
            let q = p.rotation.quaternion();
            vec![p.translation.x, p.translation.y, p.translation.z, q.i, q.j, q.k, q.w]
        };
        let line = serde_json::json!({"id": c.id, "a": {"vertices": verts(&c.a)}, "b": {"vertices": verts(&c.b)}, "pose_a": pose(&c.pa), "pose_b": pose(&c.pb)});
        writeln!(f, "{line}").unwrap();
    }
}

/// Coal's (distance, time_ns) by case id; a NaN time marks a case Coal could not take.
pub(crate) type CoalResults = BTreeMap<String, (f64, f64)>;

/// Coal's signed result by case id: (signed distance, unit normal from A to B, world frame); the
/// signed distance is minus the depth found by Coal's EPA when the bodies overlap.
pub(crate) type CoalSigned = BTreeMap<String, (f64, Vector3<f64>)>;

/// Coal results by case id: (distance, time_ns), the signed results; and the measured call overhead.
pub(crate) fn run_coal(cases: &[&Case], quick: bool, tmp: &Path) -> Result<(CoalResults, CoalSigned, f64), String> {
    let py = python().ok_or("no Python with coal found (run scripts/setup-python.sh, or set LDM_PYTHON)")?;
    let input = tmp.join("coal_cases.jsonl");
    let output = tmp.join("coal_out.jsonl");
    write_cases_jsonl(cases, &input);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/bench_coal.py");
    let (repeat, batch) = if quick { ("3", "2") } else { ("15", "20") };
    let st = Command::new(&py)
        .arg(&script)
        .arg(&input)
        .arg(&output)
        .args(["--repeat", repeat, "--batch", batch])
        .status()
        .map_err(|e| format!("cannot run {}: {e}", py.display()))?;
    if !st.success() {
        return Err(format!("bench_coal.py failed: {st}"));
    }
    let text = std::fs::read_to_string(&output).map_err(|e| e.to_string())?;
    let mut out = BTreeMap::new();
    let mut signed = BTreeMap::new();
    let mut overhead = f64::NAN;
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
        if let (Some(id), Some(t)) = (v["id"].as_str(), v["time_ns"].as_f64()) {
            // A non-finite result comes as null (JSON has no NaN): kept as NaN, counted as such.
            let d = v["distance"].as_f64().unwrap_or(f64::NAN);
            out.insert(id.to_string(), (d, t));
            let n = &v["normal"];
            let normal = Vector3::new(
                n[0].as_f64().unwrap_or(f64::NAN),
                n[1].as_f64().unwrap_or(f64::NAN),
                n[2].as_f64().unwrap_or(f64::NAN),
            );
            signed.insert(id.to_string(), (v["signed_distance"].as_f64().unwrap_or(f64::NAN), normal));
            overhead = v["overhead_ns"].as_f64().unwrap_or(f64::NAN);
        } else if let (Some(id), Some(_)) = (v["id"].as_str(), v["error"].as_str()) {
            // A case Coal could not take (it crashes on nearly flat clouds): NaN time marks it.
            out.insert(id.to_string(), (f64::NAN, f64::NAN));
        }
    }
    Ok((out, signed, overhead))
}
