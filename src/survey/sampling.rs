//! Joint configurations for the pair survey: uniform within the joint limits, seeded, the same
//! stream on every machine (ChaCha8), so a generated config can be reproduced from its header.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The range a joint is sampled in: its limits, and `[-pi, pi]` for a continuous joint (a full
/// turn covers every pose it can take).
pub fn sampling_ranges(limits: &[(f64, f64)]) -> Vec<(f64, f64)> {
    limits
        .iter()
        .map(|&(lo, hi)| {
            if lo.is_finite() && hi.is_finite() {
                (lo.min(hi), lo.max(hi))
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            }
        })
        .collect()
}

/// The default configuration: every joint at 0, or at the limit nearest to 0 when 0 is outside
/// its range (as MoveIt's default state).
pub fn default_configuration(ranges: &[(f64, f64)]) -> Vec<f64> {
    ranges.iter().map(|&(lo, hi)| 0.0f64.clamp(lo, hi)).collect()
}

/// `count` configurations: the default one first, then uniform samples within `ranges` drawn
/// from `seed`.
pub fn sample_configurations(ranges: &[(f64, f64)], count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    if count > 0 {
        out.push(default_configuration(ranges));
    }
    while out.len() < count {
        out.push(ranges.iter().map(|&(lo, hi)| if hi > lo { rng.random_range(lo..=hi) } else { lo }).collect());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_stay_in_range_and_repeat_with_the_seed() {
        let ranges = sampling_ranges(&[(-1.0, 2.0), (f64::NEG_INFINITY, f64::INFINITY), (0.5, 0.5), (0.1, 0.3)]);
        assert_eq!(ranges[1], (-std::f64::consts::PI, std::f64::consts::PI));
        let a = sample_configurations(&ranges, 500, 7);
        assert_eq!(a, sample_configurations(&ranges, 500, 7));
        assert_ne!(a[1..], sample_configurations(&ranges, 500, 8)[1..]);
        // The default configuration: 0 clamped into each range.
        assert_eq!(a[0], vec![0.0, 0.0, 0.5, 0.1]);
        for q in &a {
            for (v, (lo, hi)) in q.iter().zip(&ranges) {
                assert!(lo <= v && v <= hi, "{v} outside [{lo}, {hi}]");
            }
        }
        // Uniform enough to reach both ends of a range.
        let xs: Vec<f64> = a.iter().map(|q| q[0]).collect();
        assert!(xs.iter().any(|&x| x < -0.9) && xs.iter().any(|&x| x > 1.9));
    }
}
