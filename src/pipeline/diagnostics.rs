//! `/diagnostics` of a [`Snapshot`]: one status per pair (OK, WARN below the warning distance,
//! when the hulls overlap or when the result is not exact, STALE without a fresh pose, ERROR when
//! not computed) and one summary status for the node. Every computed pair reports its
//! `signed_distance_m` and `penetration_depth_m` (0 unless the hulls overlap; then also the
//! depth's proven bounds and exit); the summary reports the deepest overlap.
//!
//! Per-pair thresholds ([`PairLimits`], from the pairs config, docs/thresholds.md): ERROR when the
//! signed distance is below the pair's `stop_distance`, WARN below its `warn_distance` (the
//! node's `warn_distance` when the pair sets none); a FAR pair is OK with its lower bound, unless
//! that bound is below one of them (then the pair is not known to be clear: WARN).

use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};
use crate::scene::Scene;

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

/// The diagnostics thresholds of one pair, in metres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairLimits {
    /// WARN when the signed distance is below it (0: only overlaps warn).
    pub warn_distance: f64,
    /// ERROR when the signed distance is below it.
    pub stop_distance: Option<f64>,
    /// The pair's cut-off (reported only).
    pub max_distance: Option<f64>,
}

/// The limits of every pair of `scene` (index = [`Scene::pairs`] index): the config's
/// thresholds, `default_warn` (the node's `warn_distance`) where a pair sets no warn_distance.
pub fn pair_limits(scene: &Scene, default_warn: f64) -> Vec<PairLimits> {
    scene
        .pairs()
        .iter()
        .map(|p| PairLimits {
            warn_distance: p.thresholds.warn_distance.unwrap_or(default_warn),
            stop_distance: p.thresholds.stop_distance,
            max_distance: p.thresholds.max_distance,
        })
        .collect()
}

fn metres_or_none(v: Option<f64>) -> String {
    v.map_or("none".to_string(), |v| v.to_string())
}

/// The diagnostics message; `name_prefix` is the node's name (e.g. `link_distance_monitor`).
/// Every pair has the same `warn_distance` and no stop distance (see [`diagnostics_with_limits`]).
pub fn diagnostics(
    snapshot: &Snapshot,
    name_prefix: &str,
    warn_distance: f64,
    figures: &NodeFigures,
    now_ns: i64,
) -> DiagnosticArray {
    let uniform = PairLimits { warn_distance, ..Default::default() };
    diagnostics_with_limits(snapshot, name_prefix, &|_| uniform, figures, now_ns)
}

/// The diagnostics message with each pair's limits (`limits(pair index)`, the index of
/// [`Scene::pairs`]).
pub fn diagnostics_with_limits(
    snapshot: &Snapshot,
    name_prefix: &str,
    limits: &dyn Fn(usize) -> PairLimits,
    figures: &NodeFigures,
    now_ns: i64,
) -> DiagnosticArray {
    let mut status = Vec::with_capacity(snapshot.pairs.len() + 1);
    let mut worst = DiagnosticStatus::OK;
    for r in &snapshot.pairs {
        let (a, b) = (r.body_a.plain(), r.body_b.plain());
        let lim = limits(r.pair);
        let warn_distance = lim.warn_distance;
        let mut values = vec![
            kv("pose_age_s", format!("{:.6}", r.pose_age)),
            kv("approximation_error_m", r.approximation_error),
            kv("warn_distance_m", warn_distance),
            kv("stop_distance_m", metres_or_none(lim.stop_distance)),
            kv("max_distance_m", metres_or_none(lim.max_distance)),
        ];
        let below_stop = |d: f64| lim.stop_distance.is_some_and(|s| d < s);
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
                if below_stop(result.signed_distance) {
                    // An upper bound (inexact exit) below it is below it too.
                    (
                        DiagnosticStatus::ERROR,
                        format!(
                            "signed distance {:.4} m, below the stop distance {} m ({})",
                            result.signed_distance,
                            lim.stop_distance.unwrap_or_default(),
                            result.status.wire_name()
                        ),
                    )
                } else if let Some(d) = result.depth.filter(|d| !d.exit.is_exact()) {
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
                } else if warn_distance > 0.0 && result.signed_distance < warn_distance {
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
            PairOutcome::Far { lower_bound } => {
                values.push(kv("distance_lower_bound_m", format!("{lower_bound:.9}")));
                values.push(kv("status", "far"));
                let lb = *lower_bound;
                if below_stop(lb) || (warn_distance > 0.0 && lb < warn_distance) {
                    // Beyond max_distance, yet not proven clear of a threshold below it.
                    (
                        DiagnosticStatus::WARN,
                        format!(
                            "far (not computed): at least {lb:.4} m, not proven above the {} distance {} m; set max_distance at or above it",
                            if below_stop(lb) { "stop" } else { "warning" },
                            if below_stop(lb) { lim.stop_distance.unwrap_or_default() } else { warn_distance }
                        ),
                    )
                } else {
                    (
                        DiagnosticStatus::OK,
                        format!("far: at least {lb:.4} m (beyond max_distance, not computed exactly)"),
                    )
                }
            }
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
