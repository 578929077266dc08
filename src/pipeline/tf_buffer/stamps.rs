//! Stamps: the range of stamps a composed pose holds for, and how an arriving transform's stamp
//! is judged against the one held (out of order, a clock jump back, a stamp ahead of the clock).

/// An older transform than the one held, by at most this much, is an out-of-order arrival and is
/// dropped; older by more, it is taken as the publisher's clock having jumped back (a restarted
/// simulation or bag) and replaces the one held.
pub const TIME_JUMP_BACK_NS: i64 = 1_000_000_000;

/// Oldest and newest stamp (ns) of the dynamic transforms a pose was composed from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StampRange {
    pub oldest: i64,
    pub newest: i64,
}

impl StampRange {
    pub fn at(ns: i64) -> Self {
        StampRange { oldest: ns, newest: ns }
    }

    /// The range covering both.
    pub fn merge(self, other: StampRange) -> Self {
        StampRange { oldest: self.oldest.min(other.oldest), newest: self.newest.max(other.newest) }
    }

    /// The range covering both, either possibly absent.
    pub fn merge_opt(a: Option<StampRange>, b: Option<StampRange>) -> Option<StampRange> {
        match (a, b) {
            (Some(a), Some(b)) => Some(a.merge(b)),
            (a, b) => a.or(b),
        }
    }
}

/// Whether a held transform is newer than an arriving one only by being stamped ahead of the
/// clock, while the arriving one is stamped at or before it. A stamp ahead of the clock is a
/// claim about the future (clocks apart, a wrong or post-dated stamp): it must not make the
/// current transforms that follow it "out of order" until the clock catches up (issue 10,
/// item 1: a link froze for the lead of one transform). Two stamps both ahead of the clock
/// (a publisher whose clock runs ahead) are still ordered by stamp; without a clock, always.
pub(super) fn held_only_ahead_of_the_clock(held_ns: i64, arriving_ns: i64, clock_ns: Option<i64>) -> bool {
    clock_ns.is_some_and(|now| held_ns > now && arriving_ns <= now)
}
