//! The `link_distance query` command: JSON Lines in, JSON Lines out, one distance case a line.
//!
//! Input line:
//! `{"id": "c1", "a": {"vertices": [[x,y,z], ...]}, "b": {"vertices": [...]},
//!   "pose_a": [x,y,z,qx,qy,qz,qw], "pose_b": [...], "method": "qldpa" | "sa" | "exhaustive"}`
//! (vertices in each body's own frame, the body is their convex hull; poses body-to-world with the
//! quaternion in ROS order x, y, z, w; poses default to identity, method to qldpa).
//!
//! Output line: `{"id", "distance", "signed_distance", "point_a", "point_b", "normal", "status",
//! "depth", "polygon_distances", "projections", "time_ns", ...}` or `{"id", "error"}`. For every
//! status `point_b - point_a = signed_distance · normal` with a unit normal: `signed_distance` is
//! the distance when apart or touching and minus the penetration depth when the bodies overlap or
//! one contains the other; then `normal` is the direction that pushes B out of A fastest, the
//! points are the deepest points, and `depth` holds the depth's proven bounds
//! (`{"lower", "upper", "exit", "supports"}`). A bad line never stops the run; input
//! that cannot be read at all (a directory, a failing device) or a line longer than
//! [`MAX_QUERY_LINE_BYTES`] stops it with [`QueryInputError`], since no later line could be found.

use std::io::{BufRead, Read, Write};
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Translation3};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::geometry::{self, certify, convex_hull, ConvexPolyhedron, DistanceResult, Method, QueryParams};
use crate::limits::check_coordinate;
use crate::limits::shown_name;
use crate::limits::unit_quaternion;

/// Longest accepted input line, in bytes (16 MiB: about a million vertices).
///
/// Why: a line is held whole while it is parsed, so without a bound an input with no newline
/// (`/dev/zero`, a runaway producer) grows memory until the machine gives out.
pub const MAX_QUERY_LINE_BYTES: usize = 16 * 1024 * 1024;

/// Why the query input stopped being read. Each bad *line* is answered with an error line and
/// the run goes on; these end it, because the input cannot be split into further lines.
#[derive(Debug, thiserror::Error)]
pub enum QueryInputError {
    /// Reading failed (e.g. the input is a directory): retrying would fail the same way forever.
    #[error("line {line}: cannot read the input: {source}")]
    Read { line: usize, source: std::io::Error },
    /// A line without its newline within [`MAX_QUERY_LINE_BYTES`].
    #[error("line {line}: longer than the limit of {limit} bytes (docs/reliability.md); is the input JSON Lines?")]
    LineTooLong { line: usize, limit: usize },
    /// Writing the answers failed (e.g. a closed pipe).
    #[error("cannot write the answers: {0}")]
    Write(#[from] std::io::Error),
}

/// Options of the `query` command.
#[derive(Clone, Debug)]
pub struct QueryOptions {
    pub params: QueryParams,
    /// Time each case this many times (cold queries) and report the median.
    pub repeat: u32,
    /// Attach an optimality certificate to every answer.
    pub certify: bool,
}

impl Default for QueryOptions {
    fn default() -> Self {
        QueryOptions { params: QueryParams::default(), repeat: 1, certify: false }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyIn {
    vertices: Vec<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseIn {
    #[serde(default)]
    id: Option<Value>,
    a: BodyIn,
    b: BodyIn,
    #[serde(default)]
    pose_a: Option<Vec<f64>>,
    #[serde(default)]
    pose_b: Option<Vec<f64>>,
    #[serde(default)]
    method: Option<String>,
}

/// One answered case.
#[derive(Serialize, Debug, Clone, PartialEq)]
pub struct CaseOut {
    pub id: Value,
    pub distance: f64,
    /// `distance` when apart or touching, minus the penetration depth when the interiors
    /// intersect: `point_b - point_a = signed_distance · normal`.
    pub signed_distance: f64,
    pub point_a: [f64; 3],
    pub point_b: [f64; 3],
    pub normal: [f64; 3],
    pub status: &'static str,
    /// `contained` says which way: `a_in_b` or `b_in_a`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contained: Option<&'static str>,
    /// The penetration depth's certificate (`lower <= depth <= upper`, the exit that ended its
    /// computation): overlapping and contained bodies only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth: Option<geometry::DepthBounds>,
    pub exit: geometry::Exit,
    pub exact: bool,
    pub method: Method,
    pub face_a: u32,
    pub face_b: u32,
    pub polygon_distances: u32,
    pub projections: u32,
    pub swap_iterations: u32,
    pub descent_steps: u32,
    pub time_ns: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificate: Option<geometry::Certificate>,
}

/// A failed line.
#[derive(Serialize, Debug, Clone, PartialEq)]
pub struct CaseError {
    pub id: Value,
    pub error: String,
}

/// Answers one input line. `line_no` (1-based) is used in error messages.
pub fn answer_line(line: &str, line_no: usize, opts: &QueryOptions) -> Result<CaseOut, CaseError> {
    let raw: Value = serde_json::from_str(line)
        .map_err(|e| CaseError { id: Value::Null, error: format!("line {line_no}: not valid JSON: {e}") })?;
    let id = raw.get("id").cloned().unwrap_or(Value::Null);
    let err = |msg: String| CaseError { id: id.clone(), error: format!("line {line_no}: {msg}") };
    let case: CaseIn = serde_json::from_value(raw.clone()).map_err(|e| err(format!("bad case: {e}")))?;
    let method = match case.method.as_deref() {
        None | Some("qldpa") => Method::Qldpa,
        Some("sa") => Method::Sa,
        Some("exhaustive") => Method::Exhaustive,
        Some(other) => {
            return Err(err(format!(
                "unknown method {:?} (expected \"qldpa\", \"sa\" or \"exhaustive\")",
                shown_name(other)
            )))
        }
    };
    let body_a = build_body(&case.a, "a").map_err(&err)?;
    let body_b = build_body(&case.b, "b").map_err(&err)?;
    let pose_a = parse_pose(case.pose_a.as_deref(), "pose_a").map_err(&err)?;
    let pose_b = parse_pose(case.pose_b.as_deref(), "pose_b").map_err(&err)?;
    let _ = case.id;

    let repeat = opts.repeat.max(1);
    let mut times = Vec::with_capacity(repeat as usize);
    let mut result: Option<DistanceResult> = None;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let r = geometry::distance(&body_a, &pose_a, &body_b, &pose_b, method, &opts.params, None);
        times.push(t0.elapsed().as_nanos() as u64);
        result = Some(r);
    }
    times.sort_unstable();
    let time_ns = times[times.len() / 2];
    let r = result.expect("repeat >= 1");
    if !r.distance.is_finite() || !r.signed_distance.is_finite() {
        return Err(err(format!(
            "internal error: non-finite distance {} / signed distance {} (please report this case)",
            r.distance, r.signed_distance
        )));
    }
    let certificate = opts.certify.then(|| certify(&body_a, &pose_a, &body_b, &pose_b, &r));
    let contained = match r.status {
        geometry::ContactStatus::ContainedAInB => Some("a_in_b"),
        geometry::ContactStatus::ContainedBInA => Some("b_in_a"),
        _ => None,
    };
    Ok(CaseOut {
        id,
        distance: r.distance,
        signed_distance: r.signed_distance,
        point_a: r.point_a.coords.into(),
        point_b: r.point_b.coords.into(),
        normal: r.normal.into(),
        status: r.status.wire_name(),
        contained,
        depth: r.depth,
        exit: r.exit,
        exact: r.is_exact(),
        method,
        face_a: r.face_a,
        face_b: r.face_b,
        polygon_distances: r.stats.polygon_distances,
        projections: r.stats.projections,
        swap_iterations: r.stats.swap_iterations,
        descent_steps: r.stats.descent_steps,
        time_ns,
        certificate,
    })
}

fn build_body(body: &BodyIn, name: &str) -> Result<ConvexPolyhedron, String> {
    for (i, v) in body.vertices.iter().enumerate() {
        for (k, c) in v.iter().enumerate() {
            check_coordinate(*c).map_err(|e| format!("{name}.vertices[{i}][{k}]: {e}"))?;
        }
    }
    let pts: Vec<Point3<f64>> = body.vertices.iter().map(|v| Point3::new(v[0], v[1], v[2])).collect();
    convex_hull(&pts).map_err(|e| format!("body {name:?}: {e}"))
}

/// Parses `[x, y, z, qx, qy, qz, qw]` (ROS order). A quaternion is normalised when tf2 would take
/// it ([`crate::limits::unit_quaternion`]); anything else is an error.
pub fn parse_pose(pose: Option<&[f64]>, name: &str) -> Result<Isometry3<f64>, String> {
    let Some(p) = pose else { return Ok(Isometry3::identity()) };
    if p.len() != 7 {
        return Err(format!("{name} must have 7 numbers [x, y, z, qx, qy, qz, qw], got {}", p.len()));
    }
    if let Some(i) = p.iter().position(|v| !v.is_finite()) {
        return Err(format!("{name}[{i}] is not a finite number"));
    }
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        check_coordinate(p[i]).map_err(|e| format!("{name}[{i}] (translation {axis}): {e}"))?;
    }
    let q = unit_quaternion(p[3], p[4], p[5], p[6]).map_err(|e| {
        let norm = e.norm_squared.sqrt();
        format!("{name} quaternion (x, y, z, w) = ({}, {}, {}, {}) has norm {norm}, expected 1", p[3], p[4], p[5], p[6])
    })?;
    Ok(Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), q))
}

/// Runs the command over `input`, writing one line per non-empty input line to `out`.
/// Returns (answered, failed), or why the input could not be read to its end.
pub fn run_query<R: BufRead, W: Write>(
    mut input: R,
    mut out: W,
    opts: &QueryOptions,
) -> Result<(usize, usize), QueryInputError> {
    let (mut ok, mut failed) = (0usize, 0usize);
    let mut buf = Vec::new();
    let mut line_no = 0usize;
    while let Some(bytes) = next_line(&mut input, &mut buf, line_no + 1)? {
        line_no += 1;
        let answer = match std::str::from_utf8(bytes) {
            Ok(line) if line.trim().is_empty() => continue,
            Ok(line) => answer_line(line, line_no, opts),
            Err(e) => Err(CaseError {
                id: Value::Null,
                error: format!("line {line_no}: not UTF-8 text (invalid byte at offset {})", e.valid_up_to()),
            }),
        };
        let text = match answer {
            Ok(r) => {
                ok += 1;
                serde_json::to_string(&r)
            }
            Err(e) => {
                failed += 1;
                serde_json::to_string(&e)
            }
        };
        writeln!(out, "{}", text.unwrap_or_else(|e| format!("{{\"error\":\"cannot serialise answer: {e}\"}}")))?;
    }
    out.flush()?;
    Ok((ok, failed))
}

/// Reads the next line (without its `\n` / `\r\n`) into `buf`; `None` at the end of the input.
/// A read error or a line beyond [`MAX_QUERY_LINE_BYTES`] ends the input: the same error would
/// come back on every retry (a directory answers every read with EISDIR), so it is never retried.
fn next_line<'b, R: BufRead>(
    input: &mut R,
    buf: &'b mut Vec<u8>,
    line: usize,
) -> Result<Option<&'b [u8]>, QueryInputError> {
    buf.clear();
    let limit = MAX_QUERY_LINE_BYTES as u64 + 1;
    let n =
        input.by_ref().take(limit).read_until(b'\n', buf).map_err(|source| QueryInputError::Read { line, source })?;
    if n == 0 {
        return Ok(None);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
        if buf.last() == Some(&b'\r') {
            buf.pop();
        }
    } else if n as u64 == limit {
        return Err(QueryInputError::LineTooLong { line, limit: MAX_QUERY_LINE_BYTES });
    }
    Ok(Some(buf))
}
