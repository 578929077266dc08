//! The pair survey behind `link_distance init`: which link pairs of a robot are worth
//! monitoring. Every candidate pair (the scene's pairs: links with collision geometry, adjacent
//! links already left out) is measured, exactly, at seeded random configurations within the joint
//! limits; pairs in contact in every configuration, or never within the distance the user cares
//! about, are candidates to drop. Where few joints move a pair relative to each other, the claim
//! is then proven over the whole joint range by branch and bound ([`proof`]), which sampling
//! alone cannot do (a rare configuration between samples is exactly the collision a monitor is
//! for). Pure computation: no I/O; the caller gets progress through a callback.

pub mod proof;
pub mod sampling;
pub mod srdf_compare;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use nalgebra::Isometry3;

use crate::geometry::{distance, ContactStatus, ConvexPolyhedron, Method, QueryParams};
use crate::scene::{BodyId, Kinematics, Scene};
use proof::{prove, Claim, ProofOutcome};

/// What the survey does; the defaults are those of `link_distance init`.
#[derive(Clone, Debug)]
pub struct SurveyOptions {
    /// Configurations measured (the default configuration is the first).
    pub samples: usize,
    pub seed: u64,
    /// Distance (metres) below which a pair matters: a pair never closer is "far".
    pub keep_below: f64,
    /// Largest number of independent joints moving a pair for which a proof is tried.
    pub max_proof_joints: usize,
    /// Exact distances one proof may evaluate.
    pub proof_budget: usize,
    pub threads: usize,
}

impl Default for SurveyOptions {
    fn default() -> Self {
        SurveyOptions {
            samples: 5000,
            seed: 1,
            keep_below: 0.05,
            max_proof_joints: 3,
            proof_budget: 20_000,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()).min(8),
        }
    }
}

/// Why the survey could not run.
#[derive(Debug, thiserror::Error)]
pub enum SurveyError {
    #[error("the survey needs forward kinematics from joint positions, which this robot does not have: {0}")]
    Kinematics(String),
    #[error(
        "no candidate pairs: the robot has {links} link(s) with collision geometry, and every pair of them is adjacent"
    )]
    NoPairs { links: usize },
    #[error("--samples must be at least 1")]
    NoSamples,
    #[error("--keep-below must be a positive distance in metres, got {0}")]
    KeepBelow(f64),
}

/// What the survey concluded about one pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Can come within `keep_below`: monitor it.
    Monitor,
    /// In contact in every configuration (the hulls of these links overlap by construction):
    /// monitoring it reports an overlap forever. `proven`: over the whole joint range, else in
    /// every sample.
    AlwaysInContact { proven: bool },
    /// Never closer than `keep_below`. `proven`: over the whole joint range, else in every sample
    /// (which is no proof: `init` keeps such pairs unless asked to drop them).
    NeverWithin { proven: bool },
    /// No joint moves the two links relative to each other, and their distance (constant, above
    /// 0 and below `keep_below`) cannot change.
    FixedRelativePose,
}

impl Verdict {
    /// Whether `init` leaves the pair out of the generated config by default: always in
    /// contact, proven never within `keep_below`, or at a fixed distance. A pair far in every
    /// sample but not proven far is kept (sampling is no proof) unless asked otherwise.
    pub fn dropped_by_default(self) -> bool {
        matches!(
            self,
            Verdict::AlwaysInContact { .. } | Verdict::NeverWithin { proven: true } | Verdict::FixedRelativePose
        )
    }
}

/// A few words for a verdict, as the generated config and the summary print it.
pub fn verdict_words(v: Verdict) -> &'static str {
    match v {
        Verdict::Monitor => "monitored",
        Verdict::AlwaysInContact { proven: true } => "always in contact (proven)",
        Verdict::AlwaysInContact { proven: false } => "always in contact (in every sample)",
        Verdict::NeverWithin { proven: true } => "never within keep_below (proven)",
        Verdict::NeverWithin { proven: false } => "never within keep_below (in every sample, not proven)",
        Verdict::FixedRelativePose => "fixed relative pose",
    }
}

/// The survey of one pair.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PairSurvey {
    pub a: String,
    pub b: String,
    /// Independent joints that move the two links relative to each other.
    pub moving_joints: Vec<String>,
    pub samples: usize,
    /// Samples with the bodies touching or overlapping.
    pub in_contact: usize,
    /// Samples whose distance was not exact (counted, never used for a claim).
    pub inexact: usize,
    /// Least signed distance measured (samples and proof evaluations; metres), and where.
    pub closest: f64,
    pub closest_at: Vec<f64>,
    /// Greatest signed distance among the samples (metres).
    pub farthest: f64,
    pub in_contact_at_default: bool,
    /// A joint that moves this pair was sampled over part of its motion only (no range in the
    /// URDF, or an unbounded continuous joint): nothing about the pair is proven, and `init`
    /// keeps it whatever the samples say.
    pub partial_range: bool,
    /// The proof tried, if any: the claim and how it ended.
    pub proof: Option<ProofRecord>,
    pub verdict: Verdict,
}

/// One proof attempt.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ProofRecord {
    /// `in_contact`, or `at_least` with the distance.
    pub claim: String,
    #[serde(flatten)]
    pub outcome: ProofOutcome,
}

/// The whole survey.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SurveyReport {
    pub robot: String,
    pub joint_names: Vec<String>,
    /// The sampled range of each joint (continuous joints: `[-pi, pi]`).
    pub ranges: Vec<(f64, f64)>,
    /// Moving joints whose limits leave no range (`lower >= upper`; a revolute or prismatic
    /// joint without `<limit>` reads as `[0, 0]`): they are held at that one value, so every
    /// verdict holds only there.
    pub frozen_joints: Vec<String>,
    /// Continuous joints that drive a mimic joint with a non-integer multiplier or a prismatic
    /// mimic: no turn of the source repeats the poses, so no sampled range covers every pose
    /// (sampled over a wider range, never proven).
    pub unbounded_joints: Vec<String>,
    pub samples: usize,
    pub seed: u64,
    pub keep_below: f64,
    pub pairs: Vec<PairSurvey>,
}

/// Why a joint's sampled range does not cover every pose it can take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartialRange {
    /// Its limits leave no range (`lower >= upper`).
    NoRange,
    /// A continuous joint whose motion does not repeat every turn (see
    /// [`SurveyReport::unbounded_joints`]).
    Unbounded,
}

/// The range each independent joint is sampled (and proofs are made) over, and which ranges do
/// not cover the joint's motion. A continuous joint's full turn `[-pi, pi]` covers every pose when
/// every joint it drives turns by an integer multiple of it; otherwise the range is widened so
/// that each driven joint makes at least one full turn (`pi / |multiplier|`), and marked.
pub fn survey_ranges(kin: &Kinematics) -> (Vec<(f64, f64)>, Vec<Option<PartialRange>>) {
    let mut ranges = sampling::sampling_ranges(kin.joint_limits());
    let mut partial = vec![None; ranges.len()];
    for (v, (&(lo, hi), r)) in kin.joint_limits().iter().zip(ranges.iter_mut()).enumerate() {
        if lo.is_finite() && hi.is_finite() {
            if lo >= hi {
                partial[v] = Some(PartialRange::NoRange);
            }
            continue;
        }
        let driven = kin.driven_joints(v);
        let periodic = driven.iter().all(|&(kind, m)| {
            matches!(kind, crate::scene::JointKind::Revolute | crate::scene::JointKind::Continuous) && m.fract() == 0.0
        });
        if !periodic {
            let slowest = driven.iter().map(|&(_, m)| m.abs()).filter(|m| *m > 0.0).fold(1.0, f64::min);
            let half = std::f64::consts::PI / slowest;
            *r = (-half, half);
            partial[v] = Some(PartialRange::Unbounded);
        }
    }
    (ranges, partial)
}

/// Running statistics of one pair over a share of the samples.
#[derive(Clone)]
struct Tally {
    in_contact: usize,
    inexact: usize,
    closest: f64,
    closest_at: usize,
    farthest: f64,
    contact_at_default: bool,
}

impl Tally {
    fn new() -> Self {
        Tally {
            in_contact: 0,
            inexact: 0,
            closest: f64::INFINITY,
            closest_at: 0,
            farthest: f64::NEG_INFINITY,
            contact_at_default: false,
        }
    }
    fn merge(&mut self, o: &Tally) {
        self.in_contact += o.in_contact;
        self.inexact += o.inexact;
        if o.closest < self.closest {
            self.closest = o.closest;
            self.closest_at = o.closest_at;
        }
        self.farthest = self.farthest.max(o.farthest);
        self.contact_at_default |= o.contact_at_default;
    }
}

/// Exact signed distance of two link hulls at their link poses; `None` when not exact.
fn signed_distance(
    a: &ConvexPolyhedron,
    pa: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: &Isometry3<f64>,
) -> Option<(f64, bool)> {
    let r = distance(a, pa, b, pb, Method::Qldpa, &QueryParams::default(), None);
    r.is_exact().then_some((r.signed_distance, r.status != ContactStatus::Separated))
}

/// The two stages of a survey, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Measuring every pair at every sampled configuration (counts configurations).
    Sampling,
    /// Concluding each pair, with a proof where one is in reach (counts pairs).
    Proving,
}

/// Surveys every link pair of `scene` (obstacle pairs are skipped: they do not move with the
/// joints). `progress(phase, done, total)` is called from the calling thread while it works.
pub fn survey_pairs(
    scene: &Scene,
    opts: &SurveyOptions,
    mut progress: impl FnMut(Phase, usize, usize),
) -> Result<SurveyReport, SurveyError> {
    if opts.samples == 0 {
        return Err(SurveyError::NoSamples);
    }
    if !(opts.keep_below > 0.0 && opts.keep_below.is_finite()) {
        return Err(SurveyError::KeepBelow(opts.keep_below));
    }
    let kin = scene.kinematics().map_err(|e| SurveyError::Kinematics(e.to_string()))?;
    let pairs: Vec<(usize, usize)> = scene
        .pairs()
        .iter()
        .filter_map(|p| match (p.a, p.b) {
            (BodyId::Link(a), BodyId::Link(b)) => Some((a, b)),
            _ => None,
        })
        .collect();
    if pairs.is_empty() {
        return Err(SurveyError::NoPairs { links: scene.links().len() });
    }
    let (ranges, partial) = survey_ranges(kin);
    let configs = sampling::sample_configurations(&ranges, opts.samples, opts.seed);
    let threads = opts.threads.max(1);
    let tallies = measure_samples(scene, kin, &pairs, &configs, threads, &mut |d, t| progress(Phase::Sampling, d, t));
    let jobs: Vec<((usize, usize), Tally)> = pairs.iter().copied().zip(tallies).collect();
    let out = parallel_with_progress(&jobs, threads, &mut |d, t| progress(Phase::Proving, d, t), |(p, t)| {
        conclude(scene, kin, *p, t.clone(), &configs, &ranges, &partial, opts)
    });
    Ok(SurveyReport {
        robot: scene.robot_name().to_string(),
        joint_names: kin.joint_names().to_vec(),
        frozen_joints: partial
            .iter()
            .enumerate()
            .filter(|(_, p)| **p == Some(PartialRange::NoRange))
            .map(|(v, _)| kin.joint_names()[v].clone())
            .collect(),
        unbounded_joints: partial
            .iter()
            .enumerate()
            .filter(|(_, p)| **p == Some(PartialRange::Unbounded))
            .map(|(v, _)| kin.joint_names()[v].clone())
            .collect(),
        ranges,
        samples: opts.samples,
        seed: opts.seed,
        keep_below: opts.keep_below,
        pairs: out,
    })
}

/// Measures every pair at every configuration on `threads` threads; one tally per pair.
fn measure_samples(
    scene: &Scene,
    kin: &Kinematics,
    pairs: &[(usize, usize)],
    configs: &[Vec<f64>],
    threads: usize,
    progress: &mut impl FnMut(usize, usize),
) -> Vec<Tally> {
    let links = scene.links();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let merged = Mutex::new(vec![Tally::new(); pairs.len()]);
    let total = configs.len();
    std::thread::scope(|s| {
        for _ in 0..threads.min(total) {
            s.spawn(|| {
                let mut local = vec![Tally::new(); pairs.len()];
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= total {
                        break;
                    }
                    // The configurations are within the limits, so forward kinematics succeeds;
                    // a failure leaves the sample out of every tally (counted as inexact).
                    let poses = kin.forward(&configs[i]).ok();
                    for (t, &(a, b)) in local.iter_mut().zip(pairs) {
                        let r = poses.as_ref().and_then(|p| {
                            let (pa, pb) = (p.get(&links[a].name)?, p.get(&links[b].name)?);
                            signed_distance(&links[a].hull, pa, &links[b].hull, pb)
                        });
                        match r {
                            None => t.inexact += 1,
                            Some((sd, contact)) => {
                                if contact {
                                    t.in_contact += 1;
                                    if i == 0 {
                                        t.contact_at_default = true;
                                    }
                                }
                                if sd < t.closest {
                                    t.closest = sd;
                                    t.closest_at = i;
                                }
                                t.farthest = t.farthest.max(sd);
                            }
                        }
                    }
                    done.fetch_add(1, Ordering::Relaxed);
                }
                let mut m = merged.lock().unwrap();
                for (into, t) in m.iter_mut().zip(&local) {
                    into.merge(t);
                }
            });
        }
        wait_with_progress(&done, total, progress);
    });
    merged.into_inner().unwrap()
}

/// `f` over `items` on `threads` threads, results in item order, with `progress(done, total)`
/// called from the calling thread about every 100 ms.
fn parallel_with_progress<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    progress: &mut impl FnMut(usize, usize),
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.min(items.len()) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= items.len() {
                    break;
                }
                let r = f(&items[i]);
                results.lock().unwrap()[i] = Some(r);
                done.fetch_add(1, Ordering::Relaxed);
            });
        }
        wait_with_progress(&done, items.len(), progress);
    });
    results.into_inner().unwrap().into_iter().map(|r| r.expect("every item is done")).collect()
}

/// Reports `done` until it reaches `total`.
fn wait_with_progress(done: &AtomicUsize, total: usize, progress: &mut impl FnMut(usize, usize)) {
    loop {
        let d = done.load(Ordering::Relaxed);
        progress(d, total);
        if d >= total {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

/// Largest distance of a hull vertex from the link frame's origin.
fn radius(h: &ConvexPolyhedron) -> f64 {
    h.vertices().iter().map(|v| v.coords.norm()).fold(0.0, f64::max)
}

/// The verdict on one pair: from its samples, strengthened by a proof where one is in reach.
#[allow(clippy::too_many_arguments)] // one pair's whole context; called from one place
fn conclude(
    scene: &Scene,
    kin: &Kinematics,
    (ia, ib): (usize, usize),
    t: Tally,
    configs: &[Vec<f64>],
    ranges: &[(f64, f64)],
    partial: &[Option<PartialRange>],
    opts: &SurveyOptions,
) -> PairSurvey {
    let (la, lb) = (&scene.links()[ia], &scene.links()[ib]);
    // The motion bound, measured on whichever body gives the smaller bound over the ranges.
    let width = |r: &[f64]| r.iter().zip(ranges).map(|(l, (lo, hi))| l * (hi - lo)).sum::<f64>();
    let ab = kin.relative_motion_rates(&la.name, &lb.name, radius(&lb.hull), ranges);
    let ba = kin.relative_motion_rates(&lb.name, &la.name, radius(&la.hull), ranges);
    let rates = match (ab, ba) {
        (Some(x), Some(y)) => {
            if width(&x) <= width(&y) {
                x
            } else {
                y
            }
        }
        (Some(x), None) | (None, Some(x)) => x,
        (None, None) => vec![f64::INFINITY; ranges.len()],
    };
    let vars: Vec<usize> = (0..rates.len()).filter(|&v| rates[v] > 0.0).collect();
    let moving_joints = vars.iter().map(|&v| kin.joint_names()[v].clone()).collect();
    let partial_joints: Vec<&str> =
        vars.iter().filter(|&&v| partial[v].is_some()).map(|&v| kin.joint_names()[v].as_str()).collect();
    let partial_range = !partial_joints.is_empty();
    let exact_samples = configs.len() - t.inexact;
    let always = t.inexact == 0 && t.in_contact == configs.len();
    let far = exact_samples > 0 && t.in_contact == 0 && t.closest >= opts.keep_below;

    let mut closest = t.closest;
    let mut closest_at = configs[t.closest_at].clone();
    let (proof, verdict) = if vars.is_empty() {
        // Nothing moves the pair: every exact sample measured the one constant distance.
        let fixed = exact_samples > 0;
        let proof = fixed.then(|| ProofRecord {
            claim: "fixed relative pose".into(),
            outcome: ProofOutcome::FixedRelativePose { signed_distance: closest },
        });
        let verdict = match (fixed, t.in_contact > 0, closest >= opts.keep_below) {
            (false, _, _) => Verdict::Monitor,
            (true, true, _) => Verdict::AlwaysInContact { proven: true },
            (true, false, true) => Verdict::NeverWithin { proven: true },
            (true, false, false) => Verdict::FixedRelativePose,
        };
        (proof, verdict)
    } else {
        let claim = if always {
            Some(Claim::InContact)
        } else if far {
            Some(Claim::AtLeast(opts.keep_below))
        } else {
            None
        };
        let not_tried = if partial_range {
            Some(format!(
                "the sampled range of {} does not cover its motion (no limits, or a continuous joint whose motion \
                 does not repeat every turn)",
                partial_joints.join(", ")
            ))
        } else if vars.len() > opts.max_proof_joints {
            Some(format!("{} joints move this pair (proofs are tried up to --max-proof-joints)", vars.len()))
        } else {
            None
        };
        let claim_words = |c: Claim| match c {
            Claim::InContact => "in_contact".to_string(),
            Claim::AtLeast(d) => format!("at_least {d} m"),
        };
        let proof = claim.map(|claim| {
            if let Some(reason) = &not_tried {
                return ProofRecord {
                    claim: claim_words(claim),
                    outcome: ProofOutcome::NotTried { reason: reason.clone() },
                };
            }
            let base = &configs[0];
            let outcome = prove(claim, &vars, ranges, &rates, base, opts.proof_budget, |q| {
                let poses = kin.forward(q).ok()?;
                let r = signed_distance(&la.hull, poses.get(&la.name)?, &lb.hull, poses.get(&lb.name)?)?;
                if r.0 < closest {
                    closest = r.0;
                    closest_at = q.to_vec();
                }
                Some(r.0)
            });
            ProofRecord { claim: claim_words(claim), outcome }
        });
        let proven = matches!(proof, Some(ProofRecord { outcome: ProofOutcome::Proven { .. }, .. }));
        let refuted = matches!(proof, Some(ProofRecord { outcome: ProofOutcome::Refuted { .. }, .. }));
        let verdict = if always && !refuted {
            Verdict::AlwaysInContact { proven }
        } else if far && !refuted {
            Verdict::NeverWithin { proven }
        } else {
            Verdict::Monitor
        };
        (proof, verdict)
    };
    PairSurvey {
        a: la.name.clone(),
        b: lb.name.clone(),
        moving_joints,
        samples: configs.len(),
        in_contact: t.in_contact,
        inexact: t.inexact,
        closest,
        closest_at,
        farthest: t.farthest,
        in_contact_at_default: t.contact_at_default,
        partial_range,
        proof,
        verdict,
    }
}
