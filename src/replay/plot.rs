//! Signed distance over time of the closest pairs, as SVG or PNG (by the file's extension).
//!
//! The distance axis is linear, symlog or log ([`PlotScale`]): symlog keeps millimetre near misses
//! and overlaps readable next to metre-scale motion. The threshold is a labelled dashed line; when
//! a pair overlapped (signed distance below 0: minus the penetration depth) the band below 0 is
//! shaded and the overlapping samples are dots. The legend is a column to the right of the plot
//! area, so it never hides a curve.

mod axis;
mod legend;

use std::path::Path;
use std::str::FromStr;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

pub use axis::{length_label, metre_label, DistanceAxis, Symlog};
use legend::{draw_legend, Entry, Sample};

use super::summary::ReplaySummary;

/// Why the plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("plot {path}: the extension must be .svg or .png")]
    Extension { path: String },
    #[error("plot {path}: no font to draw text with: {reason} (install fonts-dejavu-core)")]
    Font { path: String, reason: String },
    #[error("plot {path}: {message}")]
    Draw { path: String, message: String },
    #[error("plot {path}: no pair has a computed distance, nothing to draw")]
    Empty { path: String },
    #[error("plot {path}: the symlog linear half-width must be a positive finite distance in m, got {value}")]
    LinearWithin { path: String, value: f64 },
}

/// Font files tried, in order, for the text of the plot.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let bytes = FONT_PATHS
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .ok_or_else(|| format!("none of {FONT_PATHS:?} exists"))?;
        let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, leaked)
            .map_err(|_| "the font file is unusable".to_string())
    })
    .clone()
}

/// How the distance axis is scaled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotScale {
    /// Metres, evenly spaced (reaches below 0 when a pair overlapped).
    #[default]
    Linear,
    /// Linear within ±c of 0 and logarithmic beyond, for both signs: overlaps (negative signed
    /// distances) and millimetre near misses next to metre-scale motion.
    Symlog,
    /// Logarithmic, positive distances only: values at or below 0 (touching or overlapping) are
    /// drawn at the axis floor, the power of ten below the smallest positive distance and the
    /// threshold.
    Log,
}

impl PlotScale {
    /// The name on the command line and in messages.
    pub fn name(self) -> &'static str {
        match self {
            PlotScale::Linear => "linear",
            PlotScale::Symlog => "symlog",
            PlotScale::Log => "log",
        }
    }
}

impl std::fmt::Display for PlotScale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PlotScale {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        [PlotScale::Linear, PlotScale::Symlog, PlotScale::Log]
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown plot scale {s:?}: expected linear, symlog or log"))
    }
}

/// Options of the plot beyond the pairs and the file.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlotOptions {
    pub scale: PlotScale,
    /// Half-width (m) of symlog's linear band around 0; `None`: [`default_linear_within`].
    pub linear_within: Option<f64>,
}

/// Symlog's default linear half-width: the power of ten at or below a tenth of the threshold,
/// so the threshold sits a decade into the logarithmic part and ticks fall on round distances;
/// 1 mm when the threshold is 0 (or not finite).
pub fn default_linear_within(threshold: f64) -> f64 {
    if threshold > 0.0 && threshold.is_finite() {
        10f64.powi((threshold / 10.0).log10().floor() as i32)
    } else {
        1e-3
    }
}

/// Fill of the band below 0 (overlap).
const OVERLAP_FILL: RGBColor = RGBColor(255, 215, 215);
/// The legend entry of the overlap band (its first line; the second says what the value is).
pub const OVERLAP_LABEL: &str = "overlap: signed distance below 0";
const OVERLAP_DETAIL: &str = "(minus the penetration depth)";
/// The legend entry of the dots on overlapping samples.
pub const OVERLAP_DOTS_LABEL: &str = "overlapping samples (dots)";

/// The legend entry of the log axis' floor (its first line; the second names the floor).
pub const FLOOR_LABEL: &str = "≤ 0 (touching or overlapping):";

/// Colours of the pairs, in the order of the legend (Tableau 10: distinct, colour-blind aware).
const PAIR_COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn pair_color(k: usize) -> RGBAColor {
    PAIR_COLORS.get(k).map_or_else(|| Palette99::pick(k).to_rgba(), |c| c.to_rgba())
}

/// The y range of the linear plot: from 0 (or 5 % below the deepest overlap) to 5 % above the
/// largest value and the threshold.
pub fn y_range(series: &[(String, Vec<(f64, f64)>)], threshold: f64) -> (f64, f64) {
    let d_max = finite_values(series).fold(threshold, f64::max).max(1e-3) * 1.05;
    let d_min = finite_values(series).fold(0.0, f64::min);
    let d_min = if d_min < 0.0 { d_min - 0.05 * (d_max - d_min) } else { 0.0 };
    (d_min, d_max)
}

fn finite_values(series: &[(String, Vec<(f64, f64)>)]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.1.iter().map(|p| p.1)).filter(|d| d.is_finite())
}

/// The distance axis for `series`: for linear [`y_range`]; for symlog from 0 (or below the
/// deepest overlap) to above the largest value and the threshold, padded by 5 % of the
/// transformed span; for log from the floor (the power of ten below the smallest positive value,
/// and the threshold, strictly below them, where values ≤ 0 are drawn) to above the largest value,
/// padded likewise.
pub fn distance_axis(series: &[(String, Vec<(f64, f64)>)], threshold: f64, scale: PlotScale, c: f64) -> DistanceAxis {
    let d_max = finite_values(series).fold(threshold.max(0.0), f64::max);
    match scale {
        PlotScale::Linear => {
            let (lo, hi) = y_range(series, threshold);
            DistanceAxis::new(scale, lo, hi, c)
        }
        PlotScale::Symlog => {
            let s = Symlog { c };
            let d_min = finite_values(series).fold(0.0, f64::min);
            let (t_lo, t_hi) = (s.forward(d_min), s.forward(d_max.max(c)));
            let pad = 0.05 * (t_hi - t_lo);
            let lo = if d_min < 0.0 { s.inverse(t_lo - pad) } else { 0.0 };
            DistanceAxis::new(scale, lo, s.inverse(t_hi + pad), c)
        }
        PlotScale::Log => {
            let floor = log_floor(series, threshold);
            let top = d_max.max(floor * 10.0).log10();
            let pad = 0.05 * (top - floor.log10());
            DistanceAxis::new(scale, floor, 10f64.powf(top + pad), c)
        }
    }
}

/// Floor of the log axis: the largest power of ten strictly below the smallest positive value
/// and the threshold, so the threshold line is always on the axis (1 mm when there is neither).
pub fn log_floor(series: &[(String, Vec<(f64, f64)>)], threshold: f64) -> f64 {
    let positive = finite_values(series).chain(std::iter::once(threshold)).filter(|d| *d > 0.0 && d.is_finite());
    let min_pos = positive.fold(f64::INFINITY, f64::min);
    if !min_pos.is_finite() {
        return 1e-3;
    }
    let mut floor = 10f64.powi(min_pos.log10().floor() as i32);
    if floor >= min_pos {
        floor /= 10.0;
    }
    floor
}

/// Draws the `count` closest pairs of `summary` (smallest signed distance first) to `path` on a
/// linear distance axis: [`plot_closest_with`] with the default options.
pub fn plot_closest(summary: &ReplaySummary, count: usize, title: &str, path: &Path) -> Result<(), PlotError> {
    plot_closest_with(summary, count, title, path, &PlotOptions::default())
}

/// Draws the `count` closest pairs of `summary` (smallest signed distance first) to `path`, with
/// the distance axis scaled as `options` says.
pub fn plot_closest_with(
    summary: &ReplaySummary,
    count: usize,
    title: &str,
    path: &Path,
    options: &PlotOptions,
) -> Result<(), PlotError> {
    let p = path.display().to_string();
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("svg" | "png")) {
        return Err(PlotError::Extension { path: p });
    }
    let c = options.linear_within.unwrap_or_else(|| default_linear_within(summary.threshold));
    if !(c > 0.0 && c.is_finite()) {
        return Err(PlotError::LinearWithin { path: p, value: c });
    }
    register_font().map_err(|reason| PlotError::Font { path: p.clone(), reason })?;
    let chosen: Vec<usize> =
        summary.closest_pairs().into_iter().filter(|&i| summary.pairs[i].min.is_some()).take(count).collect();
    if chosen.is_empty() {
        return Err(PlotError::Empty { path: p });
    }
    let series: Vec<(String, Vec<(f64, f64)>)> = chosen
        .iter()
        .map(|&i| {
            (
                format!("{} / {}", summary.pairs[i].body_a, summary.pairs[i].body_b),
                summary.pairs[i].envelope.all_points(),
            )
        })
        .collect();
    let t_max = series.iter().flat_map(|s| s.1.iter().map(|p| p.0)).fold(0.0, f64::max).max(1e-3);
    let axis = distance_axis(&series, summary.threshold, options.scale, c);
    let plot = Plot { title, series: &series, t_max, axis, threshold: summary.threshold, scale: options.scale, c };
    let size = (1200, 620);
    match ext.as_deref() {
        Some("svg") => plot.draw(SVGBackend::new(path, size).into_drawing_area()),
        _ => plot.draw(BitMapBackend::new(path, size).into_drawing_area()),
    }
    .map_err(|message| PlotError::Draw { path: p, message })
}

/// Everything one drawing needs, for either backend.
struct Plot<'a> {
    title: &'a str,
    series: &'a [(String, Vec<(f64, f64)>)],
    t_max: f64,
    axis: DistanceAxis,
    threshold: f64,
    scale: PlotScale,
    c: f64,
}

/// Width of the legend column (px), right of the plot area.
const LEGEND_WIDTH: u32 = 330;

impl Plot<'_> {
    fn y_desc(&self) -> String {
        match self.scale {
            PlotScale::Linear => "minimum signed distance (m)".into(),
            PlotScale::Symlog => {
                format!("minimum signed distance: linear within ±{}, log beyond", length_label(self.c))
            }
            PlotScale::Log => {
                format!("minimum signed distance, log (values ≤ 0 drawn at {})", length_label(self.axis.range().start))
            }
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let body = root.titled(self.title, ("sans-serif", 22)).map_err(e)?;
        let (w, _) = body.dim_in_pixel();
        let (plot_area, legend_area) = body.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
        let (lo, hi) = (self.axis.range().start, self.axis.range().end);
        let overlap_shown = self.scale != PlotScale::Log && lo < 0.0;
        let mut chart = ChartBuilder::on(&plot_area)
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(if self.scale == PlotScale::Linear { 60 } else { 75 })
            .build_cartesian_2d(0.0..self.t_max, self.axis.clone())
            .map_err(e)?;
        if overlap_shown {
            chart
                .draw_series(std::iter::once(Rectangle::new([(0.0, lo), (self.t_max, 0.0)], OVERLAP_FILL.filled())))
                .map_err(e)?;
        }
        let scale = self.scale;
        let y_desc = self.y_desc();
        chart
            .configure_mesh()
            .x_desc("time since first update (s)")
            .y_desc(y_desc.as_str())
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        if overlap_shown {
            chart
                .draw_series(LineSeries::new(vec![(0.0, 0.0), (self.t_max, 0.0)], BLACK.stroke_width(1)))
                .map_err(e)?;
        }
        let mut entries = Vec::new();
        let mut any_overlap = false;
        let mut any_non_positive = false;
        for (k, (name, pts)) in self.series.iter().enumerate() {
            let color = pair_color(k);
            // In log, values at or below the floor (touching or overlapping) are drawn on it.
            let shown: Vec<(f64, f64)> =
                pts.iter().map(|&(t, d)| (t, if scale == PlotScale::Log { d.max(lo) } else { d })).collect();
            for run in shown.split(|p| !p.1.is_finite()).filter(|r| !r.is_empty()) {
                chart.draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(2))).map_err(e)?;
            }
            // Overlapping samples: dots on the line, so an overlap stands out even where it is brief.
            let dots: Vec<(f64, f64)> = pts.iter().zip(&shown).filter(|(p, _)| p.1 < 0.0).map(|(_, s)| *s).collect();
            any_overlap |= !dots.is_empty();
            any_non_positive |= pts.iter().any(|p| p.1 <= 0.0);
            chart.draw_series(dots.into_iter().map(|p| Circle::new(p, 3, color.filled()))).map_err(e)?;
            entries.push(Entry { sample: Sample::Line(color), label: name.clone() });
        }
        if self.threshold > 0.0 && self.threshold < hi && self.threshold > lo {
            let th = self.threshold;
            let label = format!("threshold {}", length_label(th));
            chart
                .draw_series(DashedLineSeries::new(vec![(0.0, th), (self.t_max, th)], 8, 5, BLACK.stroke_width(2)))
                .map_err(e)?;
            let style = ("sans-serif", 14).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Bottom));
            chart.draw_series(std::iter::once(Text::new(label.clone(), (self.t_max * 0.995, th), style))).map_err(e)?;
            entries.push(Entry { sample: Sample::Dashed, label });
        }
        if overlap_shown {
            entries.push(Entry {
                sample: Sample::Band(OVERLAP_FILL.to_rgba()),
                label: format!("{OVERLAP_LABEL}\n{OVERLAP_DETAIL}"),
            });
        }
        if any_overlap {
            entries.push(Entry { sample: Sample::Dot, label: OVERLAP_DOTS_LABEL.into() });
        }
        if scale == PlotScale::Log && any_non_positive {
            entries.push(Entry {
                sample: Sample::Floor,
                label: format!("{FLOOR_LABEL}\ndrawn at the floor, {}", length_label(lo)),
            });
        }
        draw_legend(&legend_area, &entries)?;
        root.present().map_err(e)
    }
}

#[cfg(test)]
mod tests;
