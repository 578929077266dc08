//! The distance (y) axis of the replay plot as a plotters coordinate: linear, symlog or log.
//!
//! Plotters has no symmetric-log scale, so [`DistanceAxis`] maps a distance (m) through the
//! scale's transform to a pixel and chooses its ticks as distances, so every tick label is the
//! distance at its position. Symlog is linear within ±`c` of 0 (the band one decade wide on the
//! axis) and logarithmic beyond, for both signs, so overlaps (negative signed distances) and
//! millimetre near misses stay visible next to metre-scale motion. Log shows positive distances
//! only; the plot draws values at or below the axis floor at the floor (see `super`).

use std::ops::Range;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;

use super::PlotScale;

/// Symmetric log transform with linear half-width `c` (m): `y / c` within ±c, `±(1 + log10(|y|/c))`
/// beyond, so one unit of the transformed axis is one decade outside the band and the band itself
/// is one unit wide on each side. Continuous, odd and strictly increasing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Symlog {
    /// Half-width of the linear band around 0 (m, > 0).
    pub c: f64,
}

impl Symlog {
    /// The transformed coordinate of distance `y` (m).
    pub fn forward(&self, y: f64) -> f64 {
        let a = y.abs();
        if a <= self.c {
            y / self.c
        } else {
            y.signum() * (1.0 + (a / self.c).log10())
        }
    }

    /// The distance (m) at transformed coordinate `t`: `forward(inverse(t)) == t` up to rounding.
    pub fn inverse(&self, t: f64) -> f64 {
        let a = t.abs();
        if a <= 1.0 {
            t * self.c
        } else {
            t.signum() * self.c * 10f64.powf(a - 1.0)
        }
    }
}

/// The y coordinate of the plot: a distance range (m) and how it is scaled.
#[derive(Clone, Debug)]
pub struct DistanceAxis {
    scale: PlotScale,
    lo: f64,
    hi: f64,
    symlog: Symlog,
}

impl DistanceAxis {
    /// An axis from `lo` to `hi` (m, `lo < hi`; `lo > 0` for log), with `c` the linear
    /// half-width used by symlog (ignored by the other scales).
    pub fn new(scale: PlotScale, lo: f64, hi: f64, c: f64) -> Self {
        DistanceAxis { scale, lo, hi, symlog: Symlog { c } }
    }

    /// Position of distance `y` along the axis, in the scale's own units (m for linear,
    /// decades for log, [`Symlog::forward`] for symlog). Log clamps `y` to the floor `lo`.
    pub fn position(&self, y: f64) -> f64 {
        match self.scale {
            PlotScale::Linear => y,
            PlotScale::Log => y.max(self.lo).log10(),
            PlotScale::Symlog => self.symlog.forward(y),
        }
    }

    /// Bold ticks (labelled) within the range: decades for log; 0, ±c and the decades beyond c
    /// for symlog; plotters' round numbers for linear (at most `max` of them).
    pub fn ticks(&self, max: usize) -> Vec<f64> {
        match self.scale {
            PlotScale::Linear => RangedCoordf64::from(self.lo..self.hi).key_points(max),
            PlotScale::Log => decades(self.lo, self.hi),
            PlotScale::Symlog => {
                let c = self.symlog.c;
                let mut t: Vec<f64> = std::iter::once(0.0).chain(above(c, self.hi)).collect();
                t.extend(above(c, -self.lo).map(|v| -v));
                t.retain(|v| *v >= self.lo && *v <= self.hi);
                t.sort_by(f64::total_cmp);
                t
            }
        }
    }

    /// Light (unlabelled) grid lines: 2..9 times each decade on the log parts, fifths of c
    /// inside the symlog band, plotters' finer round numbers for linear.
    pub fn minor_ticks(&self, max: usize) -> Vec<f64> {
        let mut t = match self.scale {
            PlotScale::Linear => return RangedCoordf64::from(self.lo..self.hi).key_points(max),
            PlotScale::Log => multiples(decades(self.lo / 10.0, self.hi)),
            PlotScale::Symlog => {
                let c = self.symlog.c;
                let mut t = multiples(above(c, self.hi.max(-self.lo)).collect());
                t.extend((1..5).map(|k| k as f64 * 0.2 * c));
                let mirrored: Vec<f64> = t.iter().map(|v| -v).collect();
                t.extend(mirrored);
                t
            }
        };
        t.retain(|v| *v >= self.lo && *v <= self.hi);
        t.sort_by(f64::total_cmp);
        t
    }
}

/// `c` and the powers of ten above it up to `hi` (`c, 10^k > c, ...`), none if `hi < c`.
fn above(c: f64, hi: f64) -> impl Iterator<Item = f64> {
    let first = (c.log10().floor() + 1.0) as i32;
    let last = if hi > c { hi.log10().floor() as i32 } else { first - 1 };
    let c_itself = if hi >= c { Some(c) } else { None };
    c_itself.into_iter().chain((first..=last).map(|k| 10f64.powi(k)).filter(move |v| *v > c))
}

/// The powers of ten within `[lo, hi]` (`lo > 0`).
fn decades(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().ceil() as i32, hi.log10().floor() as i32);
    (a..=b).map(|k| 10f64.powi(k)).filter(|v| *v >= lo * (1.0 - 1e-12) && *v <= hi).collect()
}

/// 2..9 times each of `bases`.
fn multiples(bases: Vec<f64>) -> Vec<f64> {
    bases.iter().flat_map(|b| (2..10).map(move |k| k as f64 * b)).collect()
}

impl Ranged for DistanceAxis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let (p0, p1) = (self.position(self.lo), self.position(self.hi));
        let f = (self.position(*v) - p0) / (p1 - p0);
        let f = if f.is_finite() { f.clamp(-10.0, 10.0) } else { 0.0 };
        limit.0 + (f64::from(limit.1 - limit.0) * f + 1e-3).floor() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor_ticks(hint.max_num_points())
        } else {
            self.ticks(hint.max_num_points())
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// Tick labels: metres for linear, a distance with its unit for log and symlog.
impl ValueFormatter<f64> for DistanceAxis {
    fn format_ext(&self, v: &f64) -> String {
        match self.scale {
            PlotScale::Linear => metre_label(*v),
            PlotScale::Log | PlotScale::Symlog => length_label(*v),
        }
    }
}

/// A distance with its unit, for tick labels of the log and symlog axes: `1 m`, `10 cm`,
/// `1 cm`, `1 mm`, `100 µm`, `−2 mm`; three significant digits at most, trailing zeros dropped.
pub fn length_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    let (scale, unit) = if a >= 1.0 {
        (1.0, "m")
    } else if a >= 0.01 {
        (100.0, "cm")
    } else if a >= 1e-3 {
        (1e3, "mm")
    } else if a >= 1e-6 {
        (1e6, "µm")
    } else {
        (1e9, "nm")
    };
    let x = a * scale;
    let digits = (2 - x.log10().floor() as i32).clamp(0, 6) as usize;
    let mut s = format!("{x:.digits$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    format!("{}{s} {unit}", if v < 0.0 { "−" } else { "" })
}

/// Tick label of a linear axis in metres: the value rounded to the nanometre, so a tick placed
/// at 0.30000000000000004 reads `0.3`.
pub fn metre_label(v: f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    format!("{}", if r == 0.0 { 0.0 } else { r })
}
