//! A MoveIt SRDF's `<disable_collisions>` set against the survey: which disabled pairs the
//! survey agrees with, and which it contradicts. The dangerous case is a pair the SRDF disables
//! as `Never` (in collision) that the survey measured in contact or close: MoveIt's sampling
//! missed the configurations where it happens, and a planner using that SRDF does not check it.

use std::collections::HashMap;

use super::{PairSurvey, Verdict};
use crate::scene::DisabledPair;

/// How one SRDF entry compares.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SrdfFinding {
    /// The survey drops the pair too (or it is adjacent, or not a candidate: a link without
    /// collision geometry).
    Agrees { why: String },
    /// The SRDF disables a pair the survey monitors: it came within the survey's `keep_below`.
    /// `in_contact`: samples with the hulls in contact (contact where the SRDF says `Never` is a
    /// contradiction, not a judgement call).
    DisabledButClose { closest: f64, in_contact: usize, samples: usize },
    /// The SRDF disables a pair the survey found never within `keep_below` in its samples
    /// (kept by `init` unless asked to drop far pairs): consistent, but not proven.
    DisabledFarSampled { closest: f64 },
    /// A link name the robot does not have.
    UnknownLink { link: String },
}

/// One compared entry.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SrdfEntry {
    pub link1: String,
    pub link2: String,
    pub reason: String,
    pub line: u32,
    pub finding: SrdfFinding,
}

/// The comparison: every SRDF entry, and the pairs the survey drops that the SRDF does not.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SrdfComparison {
    pub entries: Vec<SrdfEntry>,
    /// Pairs the survey drops (always in contact, proven far, fixed) that the SRDF leaves on.
    pub dropped_not_in_srdf: Vec<(String, String, Verdict)>,
}

impl SrdfComparison {
    /// Entries the user should look at: pairs the SRDF disables that the survey saw close.
    pub fn contradictions(&self) -> impl Iterator<Item = &SrdfEntry> {
        self.entries.iter().filter(|e| matches!(e.finding, SrdfFinding::DisabledButClose { .. }))
    }
}

fn key(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.to_string(), b.to_string())
    } else {
        (b.to_string(), a.to_string())
    }
}

/// Compares `srdf` with the survey of `pairs`. `links` are the robot's links, `collision_links`
/// those with collision geometry, `adjacent` the pairs joined by a joint.
pub fn compare_srdf(
    srdf: &[DisabledPair],
    pairs: &[PairSurvey],
    links: &[&str],
    collision_links: &[&str],
    adjacent: &[(&str, &str)],
) -> SrdfComparison {
    let by_key: HashMap<(String, String), &PairSurvey> = pairs.iter().map(|p| (key(&p.a, &p.b), p)).collect();
    let adjacent: std::collections::HashSet<(String, String)> = adjacent.iter().map(|(a, b)| key(a, b)).collect();
    let mut in_srdf = std::collections::HashSet::new();
    let mut entries = Vec::with_capacity(srdf.len());
    for d in srdf {
        let k = key(&d.link1, &d.link2);
        in_srdf.insert(k.clone());
        let finding = if let Some(l) = [&d.link1, &d.link2].into_iter().find(|l| !links.contains(&l.as_str())) {
            SrdfFinding::UnknownLink { link: l.clone() }
        } else if adjacent.contains(&k) {
            SrdfFinding::Agrees { why: "adjacent".into() }
        } else if let Some(p) = by_key.get(&k) {
            match p.verdict {
                Verdict::Monitor => {
                    SrdfFinding::DisabledButClose { closest: p.closest, in_contact: p.in_contact, samples: p.samples }
                }
                Verdict::NeverWithin { proven: false } => SrdfFinding::DisabledFarSampled { closest: p.closest },
                v => SrdfFinding::Agrees { why: super::verdict_words(v).into() },
            }
        } else if !collision_links.contains(&d.link1.as_str()) || !collision_links.contains(&d.link2.as_str()) {
            SrdfFinding::Agrees { why: "not a candidate (a link without collision geometry)".into() }
        } else {
            SrdfFinding::Agrees { why: "not a candidate".into() }
        };
        entries.push(SrdfEntry {
            link1: d.link1.clone(),
            link2: d.link2.clone(),
            reason: d.reason.clone(),
            line: d.line,
            finding,
        });
    }
    let dropped_not_in_srdf = pairs
        .iter()
        .filter(|p| p.verdict.dropped_by_default() && !in_srdf.contains(&key(&p.a, &p.b)))
        .map(|p| (p.a.clone(), p.b.clone(), p.verdict))
        .collect();
    SrdfComparison { entries, dropped_not_in_srdf }
}
