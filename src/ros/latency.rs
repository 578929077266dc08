//! Latency samples of the node (pose received → distances published), kept in a bounded ring
//! so a node that runs for days uses constant memory.

use std::time::Duration;

/// The last [`LatencyStats::CAPACITY`] latencies.
#[derive(Clone, Debug, Default)]
pub struct LatencyStats {
    samples: Vec<Duration>,
    next: usize,
    count: u64,
}

impl LatencyStats {
    /// Small enough that a quantile (a sort of the ring) costs well under a millisecond.
    pub const CAPACITY: usize = 8192;

    pub fn record(&mut self, d: Duration) {
        if self.samples.len() < Self::CAPACITY {
            self.samples.push(d);
        } else {
            self.samples[self.next] = d;
            self.next = (self.next + 1) % Self::CAPACITY;
        }
        self.count += 1;
    }

    /// Samples recorded in all.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `q` quantile (nearest rank) of the kept samples; zero when there are none.
    pub fn quantile(&self, q: f64) -> Duration {
        if self.samples.is_empty() {
            return Duration::ZERO;
        }
        let mut s = self.samples.clone();
        s.sort_unstable();
        let rank = ((q.clamp(0.0, 1.0) * s.len() as f64).ceil() as usize).clamp(1, s.len());
        s[rank - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_quantiles() {
        let mut l = LatencyStats::default();
        for i in 1..=100 {
            l.record(Duration::from_micros(i));
        }
        assert_eq!(l.quantile(0.5), Duration::from_micros(50));
        assert_eq!(l.quantile(0.99), Duration::from_micros(99));
        assert_eq!(l.quantile(1.0), Duration::from_micros(100));
        assert_eq!(LatencyStats::default().quantile(0.5), Duration::ZERO);
    }
}
