//! What a replay found: per pair, the minimum distance and when it happened, the minimum signed
//! distance and the deepest overlap (depth and when), how long the pair spent below a threshold,
//! and which statuses it went through; plus a bounded signed-distance-over-time envelope of every
//! pair for the plot (negative where the hulls overlap).

use std::collections::BTreeMap;

use nalgebra::Point3;

use crate::msgs::PairDistance;
use crate::pipeline::{PairOutcome, Snapshot};

/// Points kept per pair for the plot; past it, neighbours are merged keeping the minimum, so a
/// brief close approach is never averaged away.
pub const ENVELOPE_POINTS: usize = 4096;

/// Signed distance over time of one pair, at most [`ENVELOPE_POINTS`] points, each the minimum
/// over its time span (so the deepest overlap of a span is kept).
#[derive(Clone, Debug, Default)]
pub struct Envelope {
    /// (seconds since the bag's first update, signed distance: minus the depth when overlapping).
    pub points: Vec<(f64, f64)>,
    /// Updates merged into each point (a power of two).
    stride: usize,
    pending: Option<(f64, f64, usize)>,
}

impl Envelope {
    fn push(&mut self, t: f64, d: f64) {
        if self.stride == 0 {
            self.stride = 1;
        }
        let (t0, dmin, n) = match self.pending.take() {
            Some((t0, m, n)) => (t0, m.min(d), n + 1),
            None => (t, d, 1),
        };
        if n < self.stride {
            self.pending = Some((t0, dmin, n));
            return;
        }
        self.points.push((t0, dmin));
        if self.points.len() >= ENVELOPE_POINTS {
            self.points =
                self.points.chunks(2).map(|c| (c[0].0, c.iter().map(|p| p.1).fold(f64::INFINITY, f64::min))).collect();
            self.stride *= 2;
        }
    }

    /// Points including a partly filled last span.
    pub fn all_points(&self) -> Vec<(f64, f64)> {
        let mut p = self.points.clone();
        if let Some((t, d, _)) = self.pending {
            p.push((t, d));
        }
        p
    }
}

/// One pair over the whole replay.
#[derive(Clone, Debug)]
pub struct PairSummary {
    pub body_a: String,
    pub body_b: String,
    /// Smallest computed distance, its bag time (ns) and witness points.
    pub min: Option<(f64, i64, Point3<f64>, Point3<f64>)>,
    /// Smallest signed distance (minus the depth when the hulls overlapped) and its bag time (ns).
    pub min_signed: Option<(f64, i64)>,
    /// Deepest overlap (penetration depth > 0, overlapping or contained) and its bag time (ns);
    /// `None` if the hulls never overlapped.
    pub deepest: Option<(f64, i64)>,
    /// Updates in which the hulls overlapped (or one contained the other).
    pub overlapping: u64,
    /// Seconds spent below the threshold (each update holds until the next one).
    pub time_below: f64,
    /// Updates per status name (`separated`, `touching`, ..., `pose_stale`, `far`).
    pub statuses: BTreeMap<&'static str, u64>,
    /// Updates whose signed distance was not exact (the distance only an upper bound, or the
    /// depth only bounded).
    pub inexact: u64,
    /// Gradient rows by status (`smooth`, `feature_switch`, ...), when rows were computed.
    pub gradients: BTreeMap<&'static str, u64>,
    /// Largest Euclidean norm of a gradient row (metres per radian or per metre): how fast the
    /// pair can close per unit of joint speed.
    pub max_row_norm: Option<f64>,
    pub envelope: Envelope,
    last: Option<(i64, bool)>,
}

/// Pose input the replay did not use, counted (each kind is also warned about): nothing
/// dropped goes unsaid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DroppedInputs {
    /// Transforms refused by the TF buffer, by kind (`undated`, `out_of_order`, `out_of_range`,
    /// `not_needed`, ...).
    pub refused_transforms: BTreeMap<String, u64>,
    /// Frames the TF buffer dropped to stay within its limits.
    pub evicted_frames: u64,
    /// Joint-state messages refused whole.
    pub refused_joint_states: u64,
    /// Joint names ignored (not independent joints of the robot).
    pub ignored_joint_names: u64,
    pub undecodable_messages: u64,
    /// Pose updates after which no pair had a distance (every pair missing, stale or not
    /// computed): no output array for them.
    pub updates_without_distance: u64,
}

impl DroppedInputs {
    /// Whether anything was dropped.
    pub fn any(&self) -> bool {
        *self != DroppedInputs::default()
    }

    /// One line naming every non-zero count.
    pub fn to_line(&self) -> String {
        let mut parts: Vec<String> =
            self.refused_transforms.iter().map(|(k, v)| format!("{v} transforms refused ({k})")).collect();
        for (n, what) in [
            (self.evicted_frames, "TF frames dropped to stay within the buffer's limits"),
            (self.refused_joint_states, "joint-state messages refused"),
            (self.ignored_joint_names, "joint names ignored"),
            (self.undecodable_messages, "undecodable messages"),
            (self.updates_without_distance, "pose updates without any distance"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        }
        parts.join(", ")
    }
}

/// The whole replay.
#[derive(Clone, Debug)]
pub struct ReplaySummary {
    pub threshold: f64,
    pub pairs: Vec<PairSummary>,
    /// Input not used, by kind.
    pub dropped: DroppedInputs,
    pub updates: u64,
    pub first_ns: Option<i64>,
    pub last_ns: Option<i64>,
}

impl ReplaySummary {
    pub fn new(pair_names: &[(String, String)], threshold: f64) -> Self {
        ReplaySummary {
            threshold,
            pairs: pair_names
                .iter()
                .map(|(a, b)| PairSummary {
                    body_a: a.clone(),
                    body_b: b.clone(),
                    min: None,
                    min_signed: None,
                    deepest: None,
                    overlapping: 0,
                    time_below: 0.0,
                    statuses: BTreeMap::new(),
                    inexact: 0,
                    gradients: BTreeMap::new(),
                    max_row_norm: None,
                    envelope: Envelope::default(),
                    last: None,
                })
                .collect(),
            dropped: DroppedInputs::default(),
            updates: 0,
            first_ns: None,
            last_ns: None,
        }
    }

    /// Takes one update evaluated at bag time `t_ns` (snapshots list every pair, in order).
    pub fn add(&mut self, snap: &Snapshot, t_ns: i64) {
        self.updates += 1;
        let first = *self.first_ns.get_or_insert(t_ns);
        self.last_ns = Some(t_ns);
        let t_s = (t_ns - first) as f64 * 1e-9;
        for r in &snap.pairs {
            let Some(p) = self.pairs.get_mut(r.pair) else { continue };
            debug_assert_eq!(p.body_a, r.body_a.plain());
            if let Some((t_prev, true)) = p.last {
                p.time_below += ((t_ns - t_prev) as f64 * 1e-9).max(0.0);
            }
            let status = match &r.outcome {
                PairOutcome::Computed { result, .. } => {
                    PairDistance::status_name(crate::pipeline::output::status_code(result.status))
                }
                other => other.exit_name(),
            };
            *p.statuses.entry(status).or_insert(0) += 1;
            if let Some(g) = &r.gradient {
                *p.gradients.entry(g.status.name()).or_insert(0) += 1;
                let norm = g.row.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !g.row.is_empty() && p.max_row_norm.is_none_or(|m| norm > m) {
                    p.max_row_norm = Some(norm);
                }
            }
            let below = match r.result() {
                Some(res) => {
                    if !res.is_exact() {
                        p.inexact += 1;
                    }
                    if p.min.is_none_or(|m| res.distance < m.0) {
                        p.min = Some((res.distance, t_ns, res.point_a, res.point_b));
                    }
                    if p.min_signed.is_none_or(|m| res.signed_distance < m.0) {
                        p.min_signed = Some((res.signed_distance, t_ns));
                    }
                    if res.status.penetrates() {
                        p.overlapping += 1;
                        let depth = res.penetration_depth();
                        if p.deepest.is_none_or(|m| depth > m.0) {
                            p.deepest = Some((depth, t_ns));
                        }
                    }
                    p.envelope.push(t_s, res.signed_distance);
                    res.distance < self.threshold
                }
                None => false,
            };
            p.last = Some((t_ns, below));
        }
    }

    /// Pair indices by increasing minimum signed distance, so the deepest overlaps come first
    /// (pairs never computed last).
    pub fn closest_pairs(&self) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.pairs.len()).collect();
        idx.sort_by(|&i, &j| {
            let d = |k: usize| self.pairs[k].min_signed.map_or(f64::INFINITY, |m| m.0);
            d(i).total_cmp(&d(j))
        });
        idx
    }

    /// A plain-text table, closest pairs first.
    pub fn to_text(&self, max_rows: usize) -> String {
        let first = self.first_ns.unwrap_or(0);
        let span = (self.last_ns.unwrap_or(first) - first) as f64 * 1e-9;
        let mut s = format!(
            "{} updates over {span:.3} s; {} pairs; threshold {} m\n{:<34} {:>12} {:>10} {:>11} {:>13} {:>22}  {}\n",
            self.updates,
            self.pairs.len(),
            self.threshold,
            "pair",
            "min dist m",
            "at s",
            "below s",
            "min signed m",
            "deepest overlap m @ s",
            "statuses"
        );
        for &i in self.closest_pairs().iter().take(max_rows) {
            let p = &self.pairs[i];
            let (d, at) = match p.min {
                Some((d, t, _, _)) => (format!("{d:.6}"), format!("{:.3}", (t - first) as f64 * 1e-9)),
                None => ("-".into(), "-".into()),
            };
            let signed = p.min_signed.map_or("-".into(), |(d, _)| format!("{d:.6}"));
            let deepest = p.deepest.map_or("-".into(), |(d, t)| format!("{d:.6} @ {:.3}", (t - first) as f64 * 1e-9));
            let st: Vec<String> = p.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
            let mut inexact = if p.inexact > 0 { format!(", {} not exact", p.inexact) } else { String::new() };
            if !p.gradients.is_empty() {
                let g: Vec<String> = p.gradients.iter().map(|(k, v)| format!("{k} {v}")).collect();
                let norm = p.max_row_norm.map_or(String::new(), |n| format!(", max |row| {n:.3}"));
                inexact.push_str(&format!("; rows: {}{norm}", g.join(", ")));
            }
            s.push_str(&format!(
                "{:<34} {d:>12} {at:>10} {:>11.3} {signed:>13} {deepest:>22}  {}{inexact}\n",
                format!("{} / {}", p.body_a, p.body_b),
                p.time_below,
                st.join(", ")
            ));
        }
        if self.pairs.len() > max_rows {
            s.push_str(&format!("... {} more pairs (see --summary-json or --csv)\n", self.pairs.len() - max_rows));
        }
        if self.dropped.any() {
            s.push_str(&format!("input not used: {}\n", self.dropped.to_line()));
        }
        s
    }

    /// The summary as JSON (for scripts).
    pub fn to_json(&self) -> serde_json::Value {
        let first = self.first_ns.unwrap_or(0);
        serde_json::json!({
            "updates": self.updates,
            "threshold_m": self.threshold,
            "dropped_inputs": {
                "refused_transforms": self.dropped.refused_transforms,
                "evicted_frames": self.dropped.evicted_frames,
                "refused_joint_states": self.dropped.refused_joint_states,
                "ignored_joint_names": self.dropped.ignored_joint_names,
                "undecodable_messages": self.dropped.undecodable_messages,
                "updates_without_distance": self.dropped.updates_without_distance,
            },
            "start_ns": self.first_ns,
            "end_ns": self.last_ns,
            "pairs": self.pairs.iter().map(|p| serde_json::json!({
                "body_a": p.body_a,
                "body_b": p.body_b,
                "min_distance_m": p.min.map(|m| m.0),
                "min_time_ns": p.min.map(|m| m.1),
                "min_time_s": p.min.map(|m| (m.1 - first) as f64 * 1e-9),
                "min_point_a": p.min.map(|m| [m.2.x, m.2.y, m.2.z]),
                "min_point_b": p.min.map(|m| [m.3.x, m.3.y, m.3.z]),
                "min_signed_distance_m": p.min_signed.map(|m| m.0),
                "min_signed_time_ns": p.min_signed.map(|m| m.1),
                "deepest_overlap_m": p.deepest.map(|m| m.0),
                "deepest_overlap_time_ns": p.deepest.map(|m| m.1),
                "deepest_overlap_time_s": p.deepest.map(|m| (m.1 - first) as f64 * 1e-9),
                "overlapping_updates": p.overlapping,
                "time_below_threshold_s": p.time_below,
                "statuses": p.statuses,
                "inexact_updates": p.inexact,
                "gradient_statuses": p.gradients,
                "max_gradient_norm": p.max_row_norm,
            })).collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_the_minimum_when_it_merges() {
        let mut e = Envelope::default();
        for i in 0..(ENVELOPE_POINTS * 3) {
            let d = if i == 5000 { -1.0 } else { i as f64 };
            e.push(i as f64, d);
        }
        let p = e.all_points();
        assert!(p.len() <= ENVELOPE_POINTS);
        assert_eq!(p.iter().map(|x| x.1).fold(f64::INFINITY, f64::min), -1.0);
        assert!(p.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
