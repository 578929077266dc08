//! `/diagnostics` of a [`Snapshot`]: one status per pair (OK, WARN below the warning distance or
//! when the distance is only an upper bound, STALE without a fresh pose, ERROR when not
//! computed) and one summary status for the node.

use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};

use super::monitor::{PairOutcome, Snapshot};
use super::output::exit_name;

/// Node-wide figures reported with the per-pair statuses.
#[derive(Clone, Debug, Default)]
pub struct NodeFigures {
    /// Distance arrays published so far.
    pub updates: u64,
    /// Distance arrays published per second, measured over the last 5 s (the node's
    /// `ros::rate::RateMeter`).
    pub publish_rate_hz: f64,
    pub latency_p50_s: f64,
    pub latency_p99_s: f64,
    pub rejected_transforms: u64,
    pub out_of_order_transforms: u64,
    /// Refused transforms by kind (`undated`, `out_of_range`, `not_needed`, ...).
    pub refused_transforms_by_kind: Vec<(String, u64)>,
    /// Child frames the TF buffer holds, and frames it dropped to stay within its limits.
    pub tf_frames_held: u64,
    pub tf_frames_evicted: u64,
    pub rejected_joint_states: u64,
    pub ignored_joint_names: u64,
    pub undecodable_messages: u64,
}

fn kv(key: &str, value: impl ToString) -> KeyValue {
    KeyValue { key: key.into(), value: value.to_string() }
}

/// The diagnostics message; `name_prefix` is the node's name (e.g. `link_distance_monitor`).
pub fn diagnostics(
    snapshot: &Snapshot,
    name_prefix: &str,
    warn_distance: f64,
    figures: &NodeFigures,
    now_ns: i64,
) -> DiagnosticArray {
    let mut status = Vec::with_capacity(snapshot.pairs.len() + 1);
    let mut worst = DiagnosticStatus::OK;
    for r in &snapshot.pairs {
        let (a, b) = (r.body_a.plain(), r.body_b.plain());
        let mut values =
            vec![kv("pose_age_s", format!("{:.6}", r.pose_age)), kv("approximation_error_m", r.approximation_error)];
        let (level, message) = match &r.outcome {
            PairOutcome::Computed { result, warm_started } => {
                values.push(kv("distance_m", format!("{:.9}", result.distance)));
                values.push(kv("status", result.status.wire_name()));
                values.push(kv("exit", exit_name(result.exit)));
                values.push(kv("warm_started", warm_started));
                values.push(kv("polygon_distances", result.stats.polygon_distances));
                if !result.is_exact() {
                    (
                        DiagnosticStatus::WARN,
                        format!("{:.4} m (an upper bound: exit {})", result.distance, exit_name(result.exit)),
                    )
                } else if warn_distance > 0.0 && result.distance < warn_distance {
                    (
                        DiagnosticStatus::WARN,
                        format!("{:.4} m, below the warning distance {warn_distance} m", result.distance),
                    )
                } else {
                    (DiagnosticStatus::OK, format!("{:.4} m ({})", result.distance, result.status.wire_name()))
                }
            }
            PairOutcome::PoseMissing { .. } | PairOutcome::PoseStale { .. } | PairOutcome::PoseSuperseded { .. } => {
                (DiagnosticStatus::STALE, r.outcome.reason().unwrap_or_default())
            }
            PairOutcome::NotComputed { .. } => (DiagnosticStatus::ERROR, r.outcome.reason().unwrap_or_default()),
        };
        worst = worst.max(level);
        status.push(DiagnosticStatus {
            level,
            name: format!("{name_prefix}: {a} / {b}"),
            message,
            hardware_id: String::new(),
            values,
        });
    }
    let summary = DiagnosticStatus {
        level: worst,
        name: format!("{name_prefix}: summary"),
        message: match snapshot.closest {
            Some(i) => {
                let r = &snapshot.pairs[i];
                let d = r.result().map_or(f64::NAN, |x| x.distance);
                format!(
                    "{} pairs, closest {} / {} at {d:.4} m",
                    snapshot.pairs.len(),
                    r.body_a.plain(),
                    r.body_b.plain()
                )
            }
            None => format!("{} pairs, none computed", snapshot.pairs.len()),
        },
        hardware_id: String::new(),
        values: vec![
            kv("updates", figures.updates),
            kv("publish_rate_hz", format!("{:.2}", figures.publish_rate_hz)),
            kv("compute_time_s", format!("{:.6}", snapshot.compute_time.as_secs_f64())),
            kv("latency_p50_s", format!("{:.6}", figures.latency_p50_s)),
            kv("latency_p99_s", format!("{:.6}", figures.latency_p99_s)),
            kv("rejected_transforms", figures.rejected_transforms),
            kv("out_of_order_transforms", figures.out_of_order_transforms),
            kv("undecodable_messages", figures.undecodable_messages),
            kv("tf_frames_held", figures.tf_frames_held),
            kv("tf_frames_evicted", figures.tf_frames_evicted),
            kv("rejected_joint_states", figures.rejected_joint_states),
            kv("ignored_joint_names", figures.ignored_joint_names),
        ]
        .into_iter()
        .chain(figures.refused_transforms_by_kind.iter().map(|(k, v)| kv(&format!("refused_transforms_{k}"), v)))
        .collect(),
    };
    status.insert(0, summary);
    DiagnosticArray { header: Header { stamp: Time::from_nanos(now_ns), frame_id: String::new() }, status }
}
