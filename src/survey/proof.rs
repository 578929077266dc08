//! Proofs over whole joint ranges, by branch and bound on a Lipschitz bound.
//!
//! The signed distance of two convex bodies changes by at most the largest displacement of a
//! point of one body relative to the other (moving every point of B by at most `δ` keeps B inside
//! `B ⊕ ball(δ)`, which is at least `d - δ` away, and a translation `δ` longer separates it when
//! the bodies overlap). `Kinematics::relative_motion_rates` bounds that displacement by
//! `Σ_v L_v |q_v - c_v|`. So on a box of joint values with centre `c` and half-widths `h`,
//! `|sd(q) - sd(c)| <= Σ_v L_v h_v`: one exact distance at the centre settles the whole box when
//! the slack is small enough, and otherwise the box is halved along its widest term. Sampling
//! cannot show that a pair never comes close; this can, for pairs that few joints move.

use std::collections::BinaryHeap;

/// What is to be shown for every configuration of the box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Claim {
    /// The signed distance is at least this (metres).
    AtLeast(f64),
    /// The bodies are in contact (signed distance at most 0).
    InContact,
}

/// How a proof attempt ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum ProofOutcome {
    /// The claim holds on the whole box; `bound` is the proven extreme (the least signed distance
    /// for `AtLeast`, the greatest for `InContact`), `boxes` the centres evaluated.
    Proven { bound: f64, boxes: usize },
    /// A configuration where the claim fails (a counterexample, so no proof can exist).
    Refuted { at: Vec<f64>, signed_distance: f64 },
    /// An evaluation was not exact, so it proves nothing.
    Inexact { at: Vec<f64> },
    /// No joint moves the two bodies relative to each other: the one exact evaluation is the
    /// signed distance in every configuration.
    FixedRelativePose { signed_distance: f64 },
    /// No proof was tried, and why (too many joints move the pair, or a joint's range does not
    /// cover its motion).
    NotTried { reason: String },
    /// The budget of evaluations ran out before every box was settled.
    BudgetExhausted { boxes: usize },
}

/// Rounding allowance (metres) added to every bound: the distances are exact to rounding, the
/// poses composed from joint values carry their own.
pub const PROOF_MARGIN_M: f64 = 1e-9;

/// Tries to prove `claim` for every `q` with `q_v` in `ranges[v]` for the variables `vars`
/// (the others are held at `base`). `rates[v]` bounds how fast variable `v` moves the bodies
/// relative to each other; `eval(q)` is the exact signed distance at `q` or `None`. At most
/// `budget` evaluations.
pub fn prove(
    claim: Claim,
    vars: &[usize],
    ranges: &[(f64, f64)],
    rates: &[f64],
    base: &[f64],
    budget: usize,
    mut eval: impl FnMut(&[f64]) -> Option<f64>,
) -> ProofOutcome {
    // Best first: the box whose bound is worst for the claim is refined next, so a
    // counterexample (if there is one) is met early and a proof's reported bound is the worst
    // settled one.
    let worst_first = |sd: f64, slack: f64| match claim {
        Claim::AtLeast(_) => -(sd - slack),
        Claim::InContact => sd + slack,
    };
    let mut q = base.to_vec();
    let mut boxes = 0;
    let mut heap: BinaryHeap<Boxed> = BinaryHeap::new();
    let mut evaluate = |b: Vec<(f64, f64)>, boxes: &mut usize| -> Result<Boxed, ProofOutcome> {
        *boxes += 1;
        for (k, &v) in vars.iter().enumerate() {
            q[v] = 0.5 * (b[k].0 + b[k].1);
        }
        let Some(sd) = eval(&q) else { return Err(ProofOutcome::Inexact { at: q.clone() }) };
        let refuted = match claim {
            Claim::AtLeast(min) => sd < min,
            Claim::InContact => sd > 0.0,
        };
        if refuted {
            return Err(ProofOutcome::Refuted { at: q.clone(), signed_distance: sd });
        }
        let terms: Vec<f64> = vars.iter().enumerate().map(|(k, &v)| rates[v] * 0.5 * (b[k].1 - b[k].0)).collect();
        let slack: f64 = terms.iter().sum::<f64>() + PROOF_MARGIN_M;
        let split = (0..terms.len()).fold(None, |best: Option<usize>, k| match best {
            Some(j) if terms[j] >= terms[k] => Some(j),
            _ => Some(k),
        });
        Ok(Boxed {
            key: worst_first(sd, slack),
            bound: match claim {
                Claim::AtLeast(_) => sd - slack,
                Claim::InContact => sd + slack,
            },
            split,
            b,
        })
    };
    let full: Vec<(f64, f64)> = vars.iter().map(|&v| ranges[v]).collect();
    match evaluate(full, &mut boxes) {
        Ok(x) => heap.push(x),
        Err(out) => return out,
    }
    while let Some(top) = heap.pop() {
        let settled = match claim {
            Claim::AtLeast(min) => top.bound >= min,
            Claim::InContact => top.bound <= 0.0,
        };
        if settled {
            // The worst box is settled, so every box is: its bound is the proven extreme.
            return ProofOutcome::Proven { bound: top.bound, boxes };
        }
        let Some(k) = top.split else {
            // Nothing moves the pair, and the one evaluation did not settle it.
            return ProofOutcome::BudgetExhausted { boxes };
        };
        let b = top.b;
        let mid = 0.5 * (b[k].0 + b[k].1);
        if !(mid > b[k].0 && mid < b[k].1) || boxes + 2 > budget {
            // The budget is spent, or the box cannot be split further in floating point.
            return ProofOutcome::BudgetExhausted { boxes };
        }
        let mut lo = b.clone();
        lo[k].1 = mid;
        let mut hi = b;
        hi[k].0 = mid;
        for half in [lo, hi] {
            match evaluate(half, &mut boxes) {
                Ok(x) => heap.push(x),
                Err(out) => return out,
            }
        }
    }
    unreachable!("the heap holds a box until the proof ends")
}

/// A box of joint values with what its centre proved.
struct Boxed {
    /// Larger is worse for the claim (refined first).
    key: f64,
    /// The bound over the box: least signed distance (`AtLeast`), greatest (`InContact`).
    bound: f64,
    /// The variable to halve next (the largest slack term); `None` when no joint moves the pair.
    split: Option<usize>,
    b: Vec<(f64, f64)>,
}

impl PartialEq for Boxed {
    fn eq(&self, o: &Self) -> bool {
        self.key.total_cmp(&o.key).is_eq()
    }
}
impl Eq for Boxed {}
impl PartialOrd for Boxed {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Boxed {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.key.total_cmp(&o.key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point at radius `r` on a turning arm against a fixed point at distance `c` from the
    /// axis: the distance is `sqrt(r² + c² - 2rc cos q)`, its rate at most `r` per radian.
    fn arm(r: f64, c: f64) -> impl Fn(&[f64]) -> Option<f64> {
        move |q: &[f64]| Some((r * r + c * c - 2.0 * r * c * q[0].cos()).sqrt())
    }

    #[test]
    fn proves_a_lower_bound_over_a_range_and_refutes_a_false_one() {
        // Over q in [1, 2], the distance is least at q = 1: sqrt(1 + 4 - 4 cos 1) = 1.7058...
        let truth = (5.0 - 4.0 * 1f64.cos()).sqrt();
        match prove(Claim::AtLeast(1.6), &[0], &[(1.0, 2.0)], &[1.0], &[0.0], 10_000, arm(1.0, 2.0)) {
            ProofOutcome::Proven { bound, .. } => assert!(bound >= 1.6 && bound <= truth, "{bound} vs {truth}"),
            other => panic!("{other:?}"),
        }
        // Below the true minimum somewhere in the range: a counterexample is found.
        match prove(Claim::AtLeast(1.75), &[0], &[(1.0, 2.0)], &[1.0], &[0.0], 10_000, arm(1.0, 2.0)) {
            ProofOutcome::Refuted { signed_distance, .. } => assert!(signed_distance < 1.75),
            other => panic!("{other:?}"),
        }
        // A bound too close to the minimum to settle within the budget.
        let tight = prove(Claim::AtLeast(truth - 1e-12), &[0], &[(1.0, 2.0)], &[1.0], &[0.0], 50, arm(1.0, 2.0));
        assert!(matches!(tight, ProofOutcome::BudgetExhausted { boxes } if boxes <= 50), "{tight:?}");
    }

    #[test]
    fn proves_contact_and_reports_inexact_evaluations() {
        // Signed distance -1 + 0.3 sin q: always below 0.
        let f = |q: &[f64]| Some(-1.0 + 0.3 * q[0].sin());
        match prove(Claim::InContact, &[0], &[(-3.0, 3.0)], &[0.3], &[0.0], 1000, f) {
            ProofOutcome::Proven { bound, .. } => assert!((-0.7 - 1e-9..0.0).contains(&bound)),
            other => panic!("{other:?}"),
        }
        let g = |q: &[f64]| if q[0] > 1.0 { None } else { Some(-1.0) };
        assert!(matches!(
            prove(Claim::InContact, &[0], &[(0.0, 3.0)], &[5.0], &[0.0], 1000, g),
            ProofOutcome::Inexact { .. }
        ));
    }

    #[test]
    fn a_box_with_no_moving_joint_is_one_evaluation() {
        let out = prove(Claim::AtLeast(0.5), &[], &[], &[], &[], 10, |_| Some(0.8));
        assert_eq!(out, ProofOutcome::Proven { bound: 0.8 - PROOF_MARGIN_M, boxes: 1 });
        let touching = prove(Claim::InContact, &[], &[], &[], &[], 10, |_| Some(0.0));
        assert_eq!(touching, ProofOutcome::BudgetExhausted { boxes: 1 });
    }
}
