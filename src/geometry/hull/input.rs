//! Stages 1 to 3: input check, working coordinates (exact power-of-two scaling and snapping)
//! and welding of points closer than the tolerance.

use nalgebra::Point3;

use crate::geometry::polyhedron::ROUNDING_FACTOR;

use super::error::HullError;
use super::vec3::{dot, sub, V3};

/// Working coordinates are multiples of `2^-SNAP_BITS` (see [`Work::new`]).
const SNAP_BITS: i32 = 80;

/// Largest supported number of points (indices are `u32`, faces need up to ~2n ids).
const MAX_POINTS: usize = (u32::MAX / 4) as usize;

/// Rejects empty input, too many points and non-finite coordinates.
pub(super) fn check_input(points: &[Point3<f64>]) -> Result<(), HullError> {
    if points.is_empty() {
        return Err(HullError::Empty);
    }
    if points.len() > MAX_POINTS {
        return Err(HullError::TooManyPoints { count: points.len(), max: MAX_POINTS });
    }
    for (index, p) in points.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(HullError::NonFinite { index, coordinate: [p.x, p.y, p.z] });
        }
    }
    Ok(())
}

/// Exponent `e` with `2^e <= x < 2^(e+1)` for finite `x > 0` (subnormals included).
pub(super) fn binary_exponent(x: f64) -> i32 {
    let biased = ((x.to_bits() >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // Subnormal: scale up exactly first.
        binary_exponent(x * 2f64.powi(64)) - 64
    } else {
        biased - 1023
    }
}

/// `x * 2^k`, in steps small enough that no intermediate power of two overflows; exact unless
/// the result is subnormal.
fn scale_pow2(mut x: f64, mut k: i32) -> f64 {
    while k > 500 {
        x *= 2f64.powi(500);
        k -= 500;
    }
    while k < -500 {
        x *= 2f64.powi(-500);
        k += 500;
    }
    x * 2f64.powi(k)
}

/// The welded cloud in working coordinates.
pub(super) struct Work {
    /// Working coordinates of the representatives (welded points).
    pub(super) pts: Vec<V3>,
    /// Input index of each representative.
    pub(super) orig: Vec<u32>,
    /// Tolerance in working units.
    pub(super) tol: f64,
    /// Largest absolute input coordinate and input extent (original units), for error reports.
    pub(super) magnitude: f64,
    pub(super) extent: f64,
}

impl Work {
    /// Scales the cloud by a power of two so that its largest coordinate is in `[0.5, 1)`, snaps
    /// to multiples of `2^-80` (moving only coordinates below `2^-80`, i.e. far below the
    /// tolerance), and welds. Power-of-two scaling commutes with rounding, so the
    /// tolerance and every float computation mean the same as on the input; the snap bounds the
    /// exponent range of the predicates' intermediate expansions (no underflow), which keeps them
    /// exact.
    pub(super) fn new(points: &[Point3<f64>]) -> Self {
        let mut magnitude: f64 = 0.0;
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            let q = [p.x, p.y, p.z];
            for a in 0..3 {
                magnitude = magnitude.max(q[a].abs());
                lo[a] = lo[a].min(q[a]);
                hi[a] = hi[a].max(q[a]);
            }
        }
        let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        let k = if magnitude > 0.0 { -(binary_exponent(magnitude) + 1) } else { 0 };
        let snap = 2f64.powi(SNAP_BITS);
        // `+ 0.0` turns -0.0 into 0.0, so that sorting by `total_cmp` is sorting by value.
        let to_work = |c: f64| (scale_pow2(c, k) * snap).round() / snap + 0.0;
        let all: Vec<V3> = points.iter().map(|p| [to_work(p.x), to_work(p.y), to_work(p.z)]).collect();

        let mut m_w: f64 = 0.0;
        let mut lo_w = [f64::INFINITY; 3];
        let mut hi_w = [f64::NEG_INFINITY; 3];
        for q in &all {
            for a in 0..3 {
                m_w = m_w.max(q[a].abs());
                lo_w[a] = lo_w[a].min(q[a]);
                hi_w[a] = hi_w[a].max(q[a]);
            }
        }
        let e_w = (0..3).map(|a| hi_w[a] - lo_w[a]).fold(0.0, f64::max);
        let tol = ROUNDING_FACTOR * m_w.max(e_w).max(f64::MIN_POSITIVE);
        let reps = weld(&all, lo_w, tol);
        let pts = reps.iter().map(|&i| all[i as usize]).collect();
        Work { pts, orig: reps, tol, magnitude, extent }
    }
}

/// Representatives of the cloud after merging points within `tol` of an earlier representative.
///
/// Points are sorted by their cell on a grid of size `2 tol`; a point is compared only with the
/// representatives of the (at most 8) cells its `tol`-ball touches that were already processed.
/// Representatives end up pairwise farther apart than `tol`, and every input point lies within
/// `tol` of its representative. A cell holds a bounded number of representatives, so this is
/// O(n log n) even for heavy clusters.
pub(super) fn weld(all: &[V3], lo: V3, tol: f64) -> Vec<u32> {
    let cell = 2.0 * tol;
    let cell_of = |p: V3| -> ([i64; 3], V3) {
        let mut key = [0i64; 3];
        let mut frac = [0.0; 3];
        for a in 0..3 {
            let t = (p[a] - lo[a]) / cell;
            let f = t.floor();
            key[a] = f as i64;
            frac[a] = t - f;
        }
        (key, frac)
    };
    let keys: Vec<[i64; 3]> = all.iter().map(|&p| cell_of(p).0).collect();
    let mut order: Vec<u32> = (0..all.len() as u32).collect();
    order.sort_unstable_by(|&i, &j| keys[i as usize].cmp(&keys[j as usize]).then(i.cmp(&j)));

    // Cells in key order, each with its range of representatives in `reps`.
    let mut cells: Vec<([i64; 3], usize, usize)> = Vec::new();
    let mut reps: Vec<u32> = Vec::new();
    let tol2 = tol * tol;
    for &i in &order {
        let p = all[i as usize];
        let (key, frac) = cell_of(p);
        let mut offsets: [[i64; 2]; 3] = [[0, 0]; 3];
        for a in 0..3 {
            // The ball of radius tol = half a cell reaches the lower neighbour iff frac < 1/2.
            offsets[a] = [if frac[a] < 0.51 { -1 } else { 0 }, if frac[a] > 0.49 { 1 } else { 0 }];
        }
        let mut found = false;
        'search: for dx in offsets[0][0]..=offsets[0][1] {
            for dy in offsets[1][0]..=offsets[1][1] {
                for dz in offsets[2][0]..=offsets[2][1] {
                    let ck = [key[0] + dx, key[1] + dy, key[2] + dz];
                    if let Ok(ci) = cells.binary_search_by(|c| c.0.cmp(&ck)) {
                        let (_, s, e) = cells[ci];
                        for &r in &reps[s..e] {
                            let d = sub(p, all[r as usize]);
                            if dot(d, d) <= tol2 {
                                found = true;
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        if found {
            continue;
        }
        match cells.last_mut() {
            Some(last) if last.0 == key => last.2 += 1,
            _ => cells.push((key, reps.len(), reps.len() + 1)),
        }
        reps.push(i);
    }
    reps
}
