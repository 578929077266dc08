//! The query service's logic: a `QueryDistances` request in, a response out, every bad request
//! answered with `success: false` and a message naming what is wrong.
//!
//! Requests and replies are bounded ([`MAX_QUERY_PAIRS`], [`MAX_QUERY_NAME_BYTES`],
//! [`MAX_QUERY_ENTRIES`], [`MAX_QUERY_REQUEST_BYTES`], [`MAX_MESSAGE_BYTES`], and a reply
//! limit the caller gives, at most [`MAX_REPLY_BYTES`]): the node answers requests on the loop
//! that also turns `/tf` into distances, so one request must cost a bounded time; and RustDDS
//! 0.15 never delivers a service reply it has to fragment (one larger than a datagram of the
//! path: ~65 kB on loopback, ~1.4 kB on Ethernet; docs/upstream/rustdds_fragmentation.md), and
//! the client then gets no later reply either, so a reply must fit one datagram. Issue 10,
//! item 12: a request for 1e5 pairs was answered with a ~19 MB reply that never reached the
//! client, and a 1 MB pair name came back whole in the error message and in the log.

use nalgebra::{Isometry3, Translation3};

use crate::limits::{clip_text, shown_name, unit_quaternion};
use crate::msgs::{Pose, QueryDistancesRequest as Req, QueryDistancesResponse as Resp};

use super::monitor::{EvalTime, Monitor};

/// Most pairs one request may name (`pairs_a`, `pairs_b`), and most pairs one reply may hold
/// (an empty request on a scene with more monitored pairs is refused too: ask for a subset).
/// 1 000 pairs are about 200 kB of reply and a few milliseconds of work.
pub const MAX_QUERY_PAIRS: usize = 1000;
/// Most entries of `link_names` / `link_poses` and of `joint_names` / `joint_positions`.
pub const MAX_QUERY_ENTRIES: usize = 1000;
/// Longest name (bytes of UTF-8) in any list of a request: ROS names are far shorter.
pub const MAX_QUERY_NAME_BYTES: usize = 256;
/// Largest request: the bytes of every name plus 56 bytes a pose and 8 a joint position (its
/// CDR size, give or take the length prefixes).
pub const MAX_QUERY_REQUEST_BYTES: usize = 256 * 1024;
/// Largest reply (CDR bytes) whatever the network: a loopback datagram (64 KiB) less RustDDS's
/// headers, heartbeat reserve and the reply's inline QoS. The node's limit is the smaller
/// [`reply_limit_for_mtu`] of its interfaces; beyond it the reply is an error naming the size.
pub const MAX_REPLY_BYTES: usize = 60_000;
/// Smallest reply limit, for a path MTU too small to say anything useful.
pub const MIN_REPLY_BYTES: usize = 1_000;
/// What a datagram spends besides the reply's CDR, rounded up: IPv4 + UDP + RTPS headers (48),
/// INFO_TS and INFO_DST (28), the DATA submessage (48), the reply's related-sample-identity
/// inline QoS (60) and the heartbeat RustDDS reserves behind it (28).
const DATAGRAM_OVERHEAD_BYTES: usize = 300;

/// The largest reply RustDDS sends unfragmented over a path of `mtu` bytes, clamped to
/// [`MIN_REPLY_BYTES`]..=[`MAX_REPLY_BYTES`] (MTU 1500: 1 200 bytes, about 6 pairs; loopback:
/// 60 000 bytes, about 300 pairs).
pub fn reply_limit_for_mtu(mtu: usize) -> usize {
    mtu.saturating_sub(DATAGRAM_OVERHEAD_BYTES).clamp(MIN_REPLY_BYTES, MAX_REPLY_BYTES)
}
/// Longest `message` of a reply, and of what the node logs about a request: longer ones are
/// cut, saying how many bytes were left out.
pub const MAX_MESSAGE_BYTES: usize = 2048;

/// Why a request was refused before any work: the limit it exceeds, with the sizes.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RequestLimitError {
    #[error("the request names {count} pairs; at most {MAX_QUERY_PAIRS} pairs per request")]
    TooManyPairs { count: usize },
    #[error("the request asks for every monitored pair, {count} pairs; at most {MAX_QUERY_PAIRS} pairs per request: name a subset in pairs_a / pairs_b")]
    TooManyMonitoredPairs { count: usize },
    #[error("{field} has {count} entries; at most {MAX_QUERY_ENTRIES}")]
    TooManyEntries { field: &'static str, count: usize },
    #[error("{field}[{index}] is {bytes} bytes long ({preview}); names are at most {MAX_QUERY_NAME_BYTES} bytes")]
    NameTooLong { field: &'static str, index: usize, bytes: usize, preview: String },
    #[error("the request is {bytes} bytes; at most {MAX_QUERY_REQUEST_BYTES} bytes")]
    RequestTooLarge { bytes: usize },
    #[error(
        "the reply would be {bytes} bytes for {pairs} pairs; at most {limit} bytes, one datagram of this network \
         (RustDDS 0.15 delivers no fragmented service reply): ask for at most {fit} pairs at a time"
    )]
    ReplyTooLarge { bytes: usize, limit: usize, pairs: usize, fit: usize },
}

/// The name lists of a request, with the field names the errors give.
fn name_lists(req: &Req) -> [(&'static str, &[String]); 4] {
    [
        ("pairs_a", &req.pairs_a),
        ("pairs_b", &req.pairs_b),
        ("link_names", &req.link_names),
        ("joint_names", &req.joint_names),
    ]
}

/// Checks `req` against the request limits, before anything else looks at it.
pub fn check_request_limits(req: &Req) -> Result<(), RequestLimitError> {
    let count = req.pairs_a.len().max(req.pairs_b.len());
    if count > MAX_QUERY_PAIRS {
        return Err(RequestLimitError::TooManyPairs { count });
    }
    let entries = [
        ("link_names", req.link_names.len()),
        ("link_poses", req.link_poses.len()),
        ("joint_names", req.joint_names.len()),
        ("joint_positions", req.joint_positions.len()),
    ];
    if let Some((field, count)) = entries.into_iter().find(|(_, n)| *n > MAX_QUERY_ENTRIES) {
        return Err(RequestLimitError::TooManyEntries { field, count });
    }
    let mut bytes = 56 * req.link_poses.len() + 8 * req.joint_positions.len();
    for (field, names) in name_lists(req) {
        for (index, name) in names.iter().enumerate() {
            if name.len() > MAX_QUERY_NAME_BYTES {
                let preview = format!("{:?}", shown_name(name));
                return Err(RequestLimitError::NameTooLong { field, index, bytes: name.len(), preview });
            }
            bytes += 4 + name.len();
        }
    }
    if bytes > MAX_QUERY_REQUEST_BYTES {
        return Err(RequestLimitError::RequestTooLarge { bytes });
    }
    Ok(())
}

fn failure(message: String) -> Resp {
    Resp { success: false, message: clip_text(&message, MAX_MESSAGE_BYTES), ..Default::default() }
}

/// A pose of the request as an isometry, or why it is unusable.
pub fn pose_to_isometry(name: &str, p: &Pose) -> Result<Isometry3<f64>, String> {
    let (t, q) = (p.position, p.orientation);
    let all = [t.x, t.y, t.z, q.x, q.y, q.z, q.w];
    if all.iter().any(|v| !v.is_finite()) {
        return Err(format!("link_poses: the pose of {name:?} is not finite: {all:?}"));
    }
    if let Err(e) = crate::limits::check_coordinates([t.x, t.y, t.z]) {
        return Err(format!("link_poses: the position of {name:?}: {e}"));
    }
    let rotation = unit_quaternion(q.x, q.y, q.z, q.w).map_err(|e| {
        format!(
            "link_poses: the orientation of {name:?} is not a unit quaternion (x y z w = {} {} {} {}, squared norm {})",
            q.x, q.y, q.z, q.w, e.norm_squared
        )
    })?;
    Ok(Isometry3::from_parts(Translation3::new(t.x, t.y, t.z), rotation))
}

/// Answers one request at time `now` with a reply of at most [`MAX_REPLY_BYTES`]: see
/// [`answer_within`].
pub fn answer(monitor: &Monitor, req: &Req, now: impl Into<EvalTime>) -> Resp {
    answer_within(monitor, req, now, MAX_REPLY_BYTES)
}

/// Answers one request at time `now`: within the limits above and a reply of at most
/// `reply_limit` bytes of CDR (itself at most [`MAX_REPLY_BYTES`]), or with an error naming
/// the limit exceeded.
pub fn answer_within(monitor: &Monitor, req: &Req, now: impl Into<EvalTime>, reply_limit: usize) -> Resp {
    if let Err(e) = check_request_limits(req) {
        return failure(e.to_string());
    }
    let limit = reply_limit.min(MAX_REPLY_BYTES);
    let resp = answer_bounded(monitor, req, now);
    match crate::bag::cdr::try_encode(&resp) {
        Ok(bytes) if bytes.len() > limit => {
            // Pairs cost about the same each (their names differ little): scale down, rounding
            // down, so the count given fits.
            let pairs = resp.distances.pairs.len();
            let fit = (pairs as u128 * limit as u128 / bytes.len() as u128) as usize;
            failure(
                RequestLimitError::ReplyTooLarge { bytes: bytes.len(), limit, pairs, fit: fit.saturating_sub(1) }
                    .to_string(),
            )
        }
        Ok(_) => resp,
        Err(e) => failure(format!("internal error: the reply cannot be encoded: {e}")),
    }
}

/// Answers a request that is within the request limits.
fn answer_bounded(monitor: &Monitor, req: &Req, now: impl Into<EvalTime>) -> Resp {
    let at: EvalTime = now.into();
    let pairs = match monitor.select_pairs(&req.pairs_a, &req.pairs_b) {
        Ok(p) => p,
        Err(e) => return failure(e.to_string()),
    };
    if pairs.len() > MAX_QUERY_PAIRS {
        return failure(RequestLimitError::TooManyMonitoredPairs { count: pairs.len() }.to_string());
    }
    // Rows when asked for, or when the node publishes them anyway.
    let rows = req.with_jacobians || monitor.settings().jacobians;
    let snapshot = match req.source {
        Req::SOURCE_CURRENT => monitor.query_current(&pairs, rows, at),
        Req::SOURCE_LINK_POSES => {
            if req.link_names.len() != req.link_poses.len() {
                return failure(format!(
                    "link_names has {} entries but link_poses has {}; give one pose per link",
                    req.link_names.len(),
                    req.link_poses.len()
                ));
            }
            let mut poses = Vec::with_capacity(req.link_names.len());
            for (n, p) in req.link_names.iter().zip(&req.link_poses) {
                match pose_to_isometry(n, p) {
                    Ok(iso) => poses.push((n.clone(), iso)),
                    Err(e) => return failure(e),
                }
            }
            monitor.query_link_poses(&pairs, &poses, rows, at)
        }
        Req::SOURCE_JOINT_POSITIONS => {
            if req.joint_names.len() != req.joint_positions.len() {
                return failure(format!(
                    "joint_names has {} entries but joint_positions has {}",
                    req.joint_names.len(),
                    req.joint_positions.len()
                ));
            }
            let q: Vec<(String, f64)> =
                req.joint_names.iter().cloned().zip(req.joint_positions.iter().copied()).collect();
            match monitor.query_joint_positions(&pairs, &q, rows, at) {
                Ok(s) => s,
                Err(e) => return failure(format!("joint_positions: {e}")),
            }
        }
        other => {
            return failure(format!(
                "unknown source {other}: use 0 (SOURCE_CURRENT), 1 (SOURCE_LINK_POSES) or 2 (SOURCE_JOINT_POSITIONS)"
            ))
        }
    };
    let missing: Vec<String> = snapshot.pairs.iter().filter_map(|r| r.outcome.reason()).collect();
    let message = if missing.is_empty() {
        String::new()
    } else {
        let text =
            format!("{} of {} pairs without a distance: {}", missing.len(), snapshot.pairs.len(), missing.join("; "));
        clip_text(&text, MAX_MESSAGE_BYTES)
    };
    Resp { success: true, message, distances: snapshot.to_msg() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Review finding: a query pose at 1e308 came back `success: true` with its pairs
    /// `pose_missing`; it is refused where it enters, naming the link and the range.
    #[test]
    fn bug_query_link_pose_beyond_the_range_became_a_status() {
        let far = Pose { position: crate::msgs::Point { x: 1e308, y: 0.0, z: 0.0 }, ..Default::default() };
        let e = pose_to_isometry("wrist", &far).unwrap_err();
        assert!(e.contains("\"wrist\"") && e.contains("coordinate range"), "{e}");
        let near = Pose { position: crate::msgs::Point { x: 1e5, y: 0.0, z: 0.0 }, ..Default::default() };
        assert!(pose_to_isometry("wrist", &near).is_ok());
    }

    fn pairs(n: usize, name: &str) -> Req {
        Req { pairs_a: vec![name.to_string(); n], pairs_b: vec!["b".to_string(); n], ..Default::default() }
    }

    #[test]
    fn reply_limit_follows_the_mtu() {
        assert_eq!(reply_limit_for_mtu(1500), 1200);
        assert_eq!(reply_limit_for_mtu(65536), MAX_REPLY_BYTES);
        assert_eq!(reply_limit_for_mtu(576), MIN_REPLY_BYTES);
    }

    #[test]
    fn request_limits_name_the_limit() {
        assert_eq!(check_request_limits(&pairs(MAX_QUERY_PAIRS, "a")), Ok(()));
        let e = check_request_limits(&pairs(100_000, "a")).unwrap_err();
        assert_eq!(e, RequestLimitError::TooManyPairs { count: 100_000 });
        assert!(e.to_string().contains("at most 1000 pairs"), "{e}");

        let huge = "n".repeat(1 << 20);
        let e = check_request_limits(&pairs(1, &huge)).unwrap_err().to_string();
        assert!(
            e.contains("pairs_a[0] is 1048576 bytes") && e.contains("at most 256 bytes") && e.contains("left out"),
            "{e}"
        );
        assert!(e.len() < 300, "{} bytes of error", e.len());

        let req = Req { joint_names: vec!["j".into(); 1001], joint_positions: vec![0.0; 1001], ..Default::default() };
        assert_eq!(
            check_request_limits(&req),
            Err(RequestLimitError::TooManyEntries { field: "joint_names", count: 1001 })
        );

        // Within every count and length limit, but too large in total.
        let name = "x".repeat(MAX_QUERY_NAME_BYTES);
        let req = Req { pairs_a: vec![name.clone(); 1000], pairs_b: vec![name; 1000], ..Default::default() };
        assert!(
            matches!(check_request_limits(&req), Err(RequestLimitError::RequestTooLarge { bytes }) if bytes > MAX_QUERY_REQUEST_BYTES)
        );
    }
}
