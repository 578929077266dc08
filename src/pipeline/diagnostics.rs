//! `/diagnostics` of a [`Snapshot`]: one status per pair (OK, WARN below the warning distance,
//! when the hulls overlap or when the result is not exact, STALE without a fresh pose, ERROR when
//! not computed) and one summary status for the node. Every computed pair reports its
//! `signed_distance_m` and `penetration_depth_m` (0 unless the hulls overlap; then also the
//! depth's proven bounds and exit); the summary reports the deepest overlap.

use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};

use super::monitor::{PairOutcome, Snapshot};
use super::output::{depth_exit_name, exit_name};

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
                values.push(kv("signed_distance_m", format!("{:.9}", result.signed_distance)));
                values.push(kv("penetration_depth_m", format!("{:.9}", result.penetration_depth())));
                if let Some(d) = &result.depth {
                    values.push(kv("penetration_depth_lower_m", format!("{:.9}", d.lower)));
                    values.push(kv("penetration_depth_upper_m", format!("{:.9}", d.upper)));
                    values.push(kv("depth_exit", depth_exit_name(d.exit)));
                }
                values.push(kv("status", result.status.wire_name()));
                values.push(kv("exit", exit_name(result.exit)));
                values.push(kv("warm_started", warm_started));
                values.push(kv("polygon_distances", result.stats.polygon_distances));
                if let Some(d) = result.depth.filter(|d| !d.exit.is_exact()) {
                    (
                        DiagnosticStatus::WARN,
                        format!(
                            "{} by {:.4} m (depth between {:.4} and {:.4} m only: depth exit {})",
                            result.status.wire_name(),
                            result.penetration_depth(),
                            d.lower,
                            d.upper,
                            depth_exit_name(d.exit)
                        ),
                    )
                } else if !result.is_exact() {
                    (
                        DiagnosticStatus::WARN,
                        format!("{:.4} m (an upper bound: exit {})", result.distance, exit_name(result.exit)),
                    )
                } else if result.status.penetrates() {
                    (
                        DiagnosticStatus::WARN,
                        format!(
                            "{} by {:.4} m (signed distance {:.4} m)",
                            result.status.wire_name(),
                            result.penetration_depth(),
                            result.signed_distance
                        ),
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
    // The deepest overlap of this snapshot (the first pair of the greatest depth).
    let penetrating = || {
        snapshot
            .pairs
            .iter()
            .filter_map(|r| r.result().filter(|x| x.status.penetrates()).map(|x| (r, x.penetration_depth())))
    };
    let overlapping = penetrating().count();
    let deepest = penetrating().fold(None, |best: Option<(&_, f64)>, (r, d)| match best {
        Some((_, bd)) if bd >= d => best,
        _ => Some((r, d)),
    });
    let summary = DiagnosticStatus {
        level: worst,
        name: format!("{name_prefix}: summary"),
        message: match snapshot.closest {
            Some(i) => {
                let r = &snapshot.pairs[i];
                match r.result() {
                    Some(x) if x.status.penetrates() => format!(
                        "{} pairs, {overlapping} overlapping, deepest {} / {} by {:.4} m",
                        snapshot.pairs.len(),
                        r.body_a.plain(),
                        r.body_b.plain(),
                        x.penetration_depth()
                    ),
                    x => format!(
                        "{} pairs, closest {} / {} at {:.4} m",
                        snapshot.pairs.len(),
                        r.body_a.plain(),
                        r.body_b.plain(),
                        x.map_or(f64::NAN, |x| x.distance)
                    ),
                }
            }
            None => format!("{} pairs, none computed", snapshot.pairs.len()),
        },
        hardware_id: String::new(),
        values: vec![
            kv(
                "deepest_overlap",
                deepest.map_or("none".to_string(), |(r, _)| format!("{} / {}", r.body_a.plain(), r.body_b.plain())),
            ),
            kv("penetration_depth_m", format!("{:.9}", deepest.map_or(0.0, |(_, d)| d))),
            kv("overlapping_pairs", overlapping),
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
