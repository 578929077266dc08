//! The measured output rate the node reports on `/diagnostics` (`publish_rate_hz`).

use std::time::{Duration, Instant};

/// Slots of the sliding window.
const SLOTS: usize = 20;
/// Length of one slot.
const SLOT: Duration = Duration::from_millis(250);

/// Events per second over a sliding window of the last [`RateMeter::WINDOW`] (5 s).
///
/// Events are counted in [`SLOTS`] slots of 250 ms, so recording one is a counter increment
/// whatever the rate (the node may publish at kilohertz rates, and keeping every instant would
/// grow with it). The window is the slot of "now" and the 19 before it, so it covers between
/// 4.75 s and 5 s; the rate is its count divided by the time it covers, or, while the first
/// event is younger than that, by the time since the first event (at least one slot, so that a
/// single event reads as a low rate, not an infinite one). When the events stop, the rate falls
/// to 0 within the window.
#[derive(Clone, Debug, Default)]
pub struct RateMeter {
    /// The first event: slot 0 starts there.
    first: Option<Instant>,
    counts: [u64; SLOTS],
    /// Index (slots since `first`) of the newest slot `counts` holds; slot `k` is held in
    /// `counts[k % SLOTS]`.
    newest: u64,
}

impl RateMeter {
    /// Length of the window the rate is measured over.
    pub const WINDOW: Duration = Duration::from_millis(250 * SLOTS as u64);

    pub fn new() -> Self {
        Self::default()
    }

    /// Counts one event at `now`.
    pub fn record(&mut self, now: Instant) {
        let first = *self.first.get_or_insert(now);
        let k = self.advance(first, now);
        self.counts[(k % SLOTS as u64) as usize] += 1;
    }

    /// Events per second over the window ending at `now` (0 before the first event).
    pub fn rate_hz(&self, now: Instant) -> f64 {
        let Some(first) = self.first else { return 0.0 };
        let k = Self::slot(first, now).max(self.newest);
        // The window holds slots oldest..=k; of them, `counts` holds those up to `newest` (the
        // later ones had no event).
        let oldest = (k + 1).saturating_sub(SLOTS as u64);
        let held = self.newest.saturating_sub(SLOTS as u64 - 1);
        let count: u64 = (oldest.max(held)..=self.newest).map(|j| self.counts[(j % SLOTS as u64) as usize]).sum();
        let start = SLOT * oldest as u32;
        let covered = now.saturating_duration_since(first).saturating_sub(start).max(SLOT);
        count as f64 / covered.as_secs_f64()
    }

    /// Index of the slot of `now` (slots since `first`).
    fn slot(first: Instant, now: Instant) -> u64 {
        (now.saturating_duration_since(first).as_nanos() / SLOT.as_nanos()) as u64
    }

    /// Moves the window to the slot of `now`, clearing the slots it passes; that slot's index.
    fn advance(&mut self, first: Instant, now: Instant) -> u64 {
        let k = Self::slot(first, now);
        if k > self.newest {
            for j in self.newest + 1..=k.min(self.newest + SLOTS as u64) {
                self.counts[(j % SLOTS as u64) as usize] = 0;
            }
            self.newest = k;
        }
        self.newest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Events every `period` from `t0 + from` to `t0 + to`.
    fn feed(m: &mut RateMeter, t0: Instant, period: Duration, from: Duration, to: Duration) {
        let mut t = from;
        while t < to {
            m.record(t0 + t);
            t += period;
        }
    }

    #[test]
    fn a_steady_stream_reads_its_rate() {
        let (mut m, t0) = (RateMeter::new(), Instant::now());
        feed(&mut m, t0, Duration::from_millis(20), Duration::ZERO, Duration::from_secs(12));
        let r = m.rate_hz(t0 + Duration::from_secs(12));
        assert!((r - 50.0).abs() < 1.0, "{r}");
        // Early on too, from the time since the first event.
        let (mut m, t0) = (RateMeter::new(), Instant::now());
        feed(&mut m, t0, Duration::from_millis(10), Duration::ZERO, Duration::from_secs(2));
        let r = m.rate_hz(t0 + Duration::from_secs(2));
        assert!((r - 100.0).abs() < 2.0, "{r}");
    }

    #[test]
    fn the_rate_follows_a_change_within_the_window_and_falls_to_zero_when_events_stop() {
        let (mut m, t0) = (RateMeter::new(), Instant::now());
        feed(&mut m, t0, Duration::from_millis(10), Duration::ZERO, Duration::from_secs(10));
        feed(&mut m, t0, Duration::from_millis(40), Duration::from_secs(10), Duration::from_secs(20));
        let r = m.rate_hz(t0 + Duration::from_secs(20));
        assert!((r - 25.0).abs() < 1.0, "{r}");
        let r = m.rate_hz(t0 + Duration::from_secs(20) + RateMeter::WINDOW);
        assert_eq!(r, 0.0);
        // Long gaps: every slot the window passed is cleared.
        m.record(t0 + Duration::from_secs(100));
        let r = m.rate_hz(t0 + Duration::from_secs(100));
        assert!((r - 1.0 / (RateMeter::WINDOW - SLOT).as_secs_f64()).abs() < 1e-9, "{r}");
    }

    #[test]
    fn no_event_reads_zero_and_one_event_is_finite() {
        let (mut m, t0) = (RateMeter::new(), Instant::now());
        assert_eq!(m.rate_hz(t0), 0.0);
        m.record(t0);
        assert_eq!(m.rate_hz(t0), 4.0);
    }
}
