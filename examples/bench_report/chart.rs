//! The speed–accuracy chart of `docs/benchmarks.md` (section 6) and its data file.
//!
//! One log-log panel per group of bodies (median time per query in µs against the worst error
//! relative to the body size), each method with one marker shape and colour in every panel, one
//! legend for the whole figure in its own cell, and each panel's Pareto frontier (the points no
//! other method beats on both time and error) as a dashed staircase. The points are saved as
//! `speed_accuracy.json` next to the chart, so `--chart-only` redraws the chart from that file
//! alone in seconds instead of a full benchmark run.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::{Deserialize, Serialize};

/// One method on one group of bodies: what the chart draws and the table of section 6 lists.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ChartPoint {
    pub(crate) method: String,
    pub(crate) group: String,
    /// Median time per query (µs); `None` when the method was not measured.
    pub(crate) median_time_us: Option<f64>,
    /// Worst |d − d_ref| / body size over the group's cases (1 for a penetration method with
    /// failures in the group).
    pub(crate) worst_error: Option<f64>,
    pub(crate) median_error: Option<f64>,
}

impl ChartPoint {
    /// From the report's tuple (method, group, median time in ns, worst error, median error);
    /// NaN (not measured) becomes `None`, since JSON has no NaN.
    pub(crate) fn from_measured(p: &(String, &'static str, f64, f64, f64)) -> Self {
        let some = |x: f64| Some(x).filter(|v| v.is_finite());
        ChartPoint {
            method: p.0.clone(),
            group: p.1.to_string(),
            median_time_us: some(p.2 / 1000.0),
            worst_error: some(p.3),
            median_error: some(p.4),
        }
    }
}

/// The contents of `speed_accuracy.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ChartData {
    /// Which run the numbers come from.
    pub(crate) source: String,
    /// What the fields mean.
    pub(crate) fields: String,
    pub(crate) points: Vec<ChartPoint>,
}

/// What the fields of [`ChartPoint`] mean, written into the file.
pub(crate) const FIELDS: &str = "median_time_us: median time per query (µs, cold unless the method says tracked); \
worst_error / median_error: |d - d_ref| / body size over the group's cases (signed distance for the penetration \
groups; 1 for a method with failures in a group); null: not measured";

/// Errors below this (exact results among them) are drawn at it: a log axis has no 0.
pub(crate) const ERROR_FLOOR: f64 = 1e-17;

/// Writes `data` as `speed_accuracy.json` in `dir` and draws `speed_accuracy.svg` and `.png`
/// there from it.
pub(crate) fn save_and_draw(data: &ChartData, dir: &Path) -> Result<(), String> {
    let json = dir.join("speed_accuracy.json");
    let text = serde_json::to_string_pretty(data).map_err(|e| format!("{}: {e}", json.display()))?;
    std::fs::write(&json, text + "\n").map_err(|e| format!("{}: {e}", json.display()))?;
    chart(data, dir)
}

/// Reads `json` (a [`ChartData`]) and draws the chart into `dir`: `--chart-only`.
pub(crate) fn chart_only(json: &Path, dir: &Path) -> Result<usize, String> {
    let text = std::fs::read_to_string(json).map_err(|e| format!("{}: {e}", json.display()))?;
    let data: ChartData = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", json.display()))?;
    if data.points.is_empty() {
        return Err(format!("{}: no points to draw", json.display()));
    }
    chart(&data, dir)?;
    Ok(data.points.len())
}

fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let font = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"]
            .iter()
            .find_map(|p| std::fs::read(p).ok());
        // Text layout needs a font for both backends (plotters' pure-Rust ab_glyph renderer).
        let bytes = font.ok_or("no DejaVuSans.ttf found (install fonts-dejavu-core)")?;
        let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, leaked)
            .map_err(|_| "cannot register font".to_string())
    })
    .clone()
}

/// Draws `speed_accuracy.svg` and `speed_accuracy.png` into `dir`.
pub(crate) fn chart(data: &ChartData, dir: &Path) -> Result<(), String> {
    register_font()?;
    let groups = groups(&data.points);
    let size = (1000, 60 + 390 * rows(groups.len()) as u32);
    let svg = dir.join("speed_accuracy.svg");
    draw_chart(SVGBackend::new(&svg, size).into_drawing_area(), data, &groups)?;
    let png = dir.join("speed_accuracy.png");
    draw_chart(BitMapBackend::new(&png, size).into_drawing_area(), data, &groups)
}

/// Rows of the two-column grid: the panels and the legend's cell.
fn rows(groups: usize) -> usize {
    (groups + 2) / 2
}

/// The groups in the order they first appear.
fn groups(points: &[ChartPoint]) -> Vec<String> {
    let mut g: Vec<String> = Vec::new();
    for p in points {
        if !g.contains(&p.group) {
            g.push(p.group.clone());
        }
    }
    g
}

/// A marker: a regular polygon (or a circle), its colour and size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Marker {
    /// Corners (0: a circle).
    corners: u32,
    /// Rotation of the first corner from straight up (degrees).
    turn: f64,
    color: RGBColor,
    /// Circumradius (px).
    size: i32,
}

/// A legend entry: the label and the methods (as the report names them) drawn with its marker.
pub(crate) struct Style {
    pub(crate) label: &'static str,
    pub(crate) methods: &'static [&'static str],
    pub(crate) marker: Marker,
}

const fn m(corners: u32, turn: f64, (r, g, b): (u8, u8, u8), size: i32) -> Marker {
    Marker { corners, turn, color: RGBColor(r, g, b), size }
}

/// Every method's marker, in the order of the legend. A distance method and its penetration
/// counterpart (same library) share one: the panels say which kind of query they show. The swap
/// algorithm's tolerances share a shape and colour family, shrinking and darkening as the
/// tolerance tightens, so a tighter one drawn over a looser one at the same point stays visible.
pub(crate) const STYLES: &[Style] = &[
    Style { label: "QLDPA (cold)", methods: &["QLDPA", "QLDPA (depth)"], marker: m(0, 0.0, (31, 119, 180), 7) },
    Style {
        label: "QLDPA tracked (warm; depth)",
        methods: &["QLDPA tracked (depth)"],
        marker: m(4, 0.0, (23, 190, 207), 8),
    },
    Style {
        label: "parry3d-f64 (GJK; EPA for depth)",
        methods: &["parry3d-f64 GJK", "parry3d-f64 EPA (depth)"],
        marker: m(4, 45.0, (255, 127, 14), 8),
    },
    Style { label: "parry3d (f32) GJK", methods: &["parry3d (f32) GJK"], marker: m(3, 180.0, (214, 39, 40), 8) },
    Style {
        label: "Coal, Python (GJK; EPA for depth)",
        methods: &["Coal (Python)", "Coal EPA (Python) (depth)"],
        marker: m(3, 0.0, (44, 160, 44), 8),
    },
    Style { label: "swap algorithm eps=1e-4", methods: &["SA eps=1e-4"], marker: m(5, 0.0, (200, 170, 230), 9) },
    Style { label: "swap algorithm eps=1e-6", methods: &["SA eps=1e-6"], marker: m(5, 0.0, (160, 120, 200), 8) },
    Style { label: "swap algorithm eps=1e-8", methods: &["SA eps=1e-8"], marker: m(5, 0.0, (120, 70, 170), 6) },
    Style { label: "swap algorithm eps=1e-10", methods: &["SA eps=1e-10"], marker: m(5, 0.0, (75, 25, 120), 4) },
];

/// Marker of a method the table does not know: grey circle, labelled with its own name.
const UNKNOWN: Marker = m(0, 0.0, (128, 128, 128), 6);

/// Where `p` is drawn: (median time µs, worst error raised to [`ERROR_FLOOR`]); `None` when it
/// was not measured.
fn drawn_at(p: &ChartPoint) -> Option<(f64, f64)> {
    Some((p.median_time_us.filter(|t| *t > 0.0)?, p.worst_error?.max(ERROR_FLOOR)))
}

/// The legend entries for the drawn `points`: the known styles present, then any unknown method
/// by name.
pub(crate) fn legend(points: &[ChartPoint]) -> Vec<(String, Marker)> {
    let points: Vec<&ChartPoint> = points.iter().filter(|p| drawn_at(p).is_some()).collect();
    let mut out: Vec<(String, Marker)> = STYLES
        .iter()
        .filter(|s| points.iter().any(|p| s.methods.contains(&p.method.as_str())))
        .map(|s| (s.label.to_string(), s.marker))
        .collect();
    for p in &points {
        if marker_of(&p.method).is_none() && !out.iter().any(|(l, _)| *l == p.method) {
            out.push((p.method.clone(), UNKNOWN));
        }
    }
    out
}

/// The marker a method is drawn with, `None` for a method not in [`STYLES`].
pub(crate) fn marker_of(method: &str) -> Option<Marker> {
    STYLES.iter().find(|s| s.methods.contains(&method)).map(|s| s.marker)
}

/// The points of `pts` (time, error) that no other point beats on both: no other is at least as
/// fast and as accurate and strictly better on one. Sorted by time (errors then decrease).
pub(crate) fn pareto(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut front: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|&(t, e)| !pts.iter().any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e)))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    front.dedup();
    front
}

/// The marker's outline centred at `at` (pixels); a circle is drawn as a 24-gon.
fn marker_points(mk: Marker, at: (i32, i32)) -> Vec<(i32, i32)> {
    let (n, r) = if mk.corners == 0 { (24, f64::from(mk.size) - 1.0) } else { (mk.corners, f64::from(mk.size)) };
    (0..n)
        .map(|k| {
            let a = (mk.turn + 360.0 * f64::from(k) / f64::from(n)).to_radians();
            (at.0 + (r * a.sin()).round() as i32, at.1 - (r * a.cos()).round() as i32)
        })
        .collect()
}

fn marker_element(mk: Marker) -> Polygon<(i32, i32)> {
    Polygon::new(marker_points(mk, (0, 0)), mk.color.filled())
}

/// Labelled ticks of a log time axis over `[lo, hi]` µs: the finer the range, the more steps per
/// decade (up to 1, 1.5, 2, 3, 4, 5, 6, 8 within one decade; decades beyond three).
fn time_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let steps: &[f64] = match hi / lo {
        r if r <= 12.0 => &[1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0],
        r if r <= 40.0 => &[1.0, 2.0, 3.0, 5.0],
        r if r <= 1000.0 => &[1.0, 2.0, 5.0],
        _ => &[1.0],
    };
    multiples(lo, hi, steps)
}

/// `s · 10^k` for every step `s` and decade `k`, within `[lo, hi]`.
fn multiples(lo: f64, hi: f64, steps: &[f64]) -> Vec<f64> {
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    // Dividing by 10^-k for negative k gives the nearest double to s · 10^k (0.6, not 0.6000000000000001).
    let at = |s: f64, k: i32| if k < 0 { s / 10f64.powi(-k) } else { s * 10f64.powi(k) };
    (a..=b).flat_map(|k| steps.iter().map(move |s| at(*s, k))).filter(|v| *v >= lo && *v <= hi).collect()
}

fn number_label(v: f64) -> String {
    format!("{}", (v * 1e6).round() / 1e6)
}

fn error_label(v: f64) -> String {
    if v == 1.0 {
        "1".into()
    } else {
        format!("{v:.0e}")
    }
}

pub(crate) fn draw_chart<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    data: &ChartData,
    groups: &[String],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let body = root
        .titled("Speed against accuracy: one panel per group of bodies (lower left is better)", ("sans-serif", 22))
        .map_err(e)?;
    let cells = body.split_evenly((rows(groups.len()), 2));
    for (group, cell) in groups.iter().zip(&cells) {
        panel(cell, group, &data.points)?;
    }
    if let Some(cell) = cells.get(groups.len()) {
        legend_cell(cell, data)?;
    }
    root.present().map_err(e)
}

/// One group's panel.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    group: &str,
    points: &[ChartPoint],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let pts: Vec<(&ChartPoint, f64, f64)> =
        points.iter().filter(|p| p.group == group).filter_map(|p| drawn_at(p).map(|(t, e)| (p, t, e))).collect();
    let tmin = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let tmax = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    let (lo, hi) = if pts.is_empty() { (0.1, 10.0) } else { (tmin / 1.6, tmax * 1.6) };
    let x_ticks = time_ticks(lo, hi);
    let x_light = multiples(lo, hi, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    let y_ticks = vec![1e-16, 1e-12, 1e-8, 1e-4, 1.0];
    let y_light = multiples(ERROR_FLOOR, 1.0, &[1.0]);
    let mut chart = ChartBuilder::on(area)
        .caption(group, ("sans-serif", 18))
        .margin(10)
        .margin_right(18)
        .x_label_area_size(42)
        .y_label_area_size(62)
        .build_cartesian_2d(
            (lo..hi).log_scale().with_key_points(x_ticks).with_light_points(x_light),
            (ERROR_FLOOR / 2.0..3.0).log_scale().with_key_points(y_ticks).with_light_points(y_light),
        )
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("median time per query (µs)")
        .y_desc("worst error / body size (0 at 1e-17)")
        .x_label_formatter(&|v| number_label(*v))
        .y_label_formatter(&|v| error_label(*v))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    let front = pareto(&pts.iter().map(|p| (p.1, p.2)).collect::<Vec<_>>());
    if front.len() > 1 {
        let mut stairs = vec![front[0]];
        for w in front.windows(2) {
            stairs.push((w[1].0, w[0].1));
            stairs.push(w[1]);
        }
        chart.draw_series(DashedLineSeries::new(stairs, 6, 4, RGBColor(90, 90, 90).stroke_width(2))).map_err(e)?;
    }
    // The swap algorithm's tolerances joined in order, so its trade-off reads as one curve.
    let sa: Vec<(f64, f64)> = ["SA eps=1e-4", "SA eps=1e-6", "SA eps=1e-8", "SA eps=1e-10"]
        .iter()
        .filter_map(|name| pts.iter().find(|p| p.0.method == *name).map(|p| (p.1, p.2)))
        .collect();
    chart.draw_series(LineSeries::new(sa, RGBColor(160, 120, 200).stroke_width(1))).map_err(e)?;
    // Larger markers first, so a smaller one at the same point is drawn over it.
    let mut drawn: Vec<(Marker, (f64, f64))> =
        pts.iter().map(|p| (marker_of(&p.0.method).unwrap_or(UNKNOWN), (p.1, p.2))).collect();
    drawn.sort_by_key(|d| -d.0.size);
    chart.draw_series(drawn.into_iter().map(|(mk, at)| EmptyElement::at(at) + marker_element(mk))).map_err(e)?;
    Ok(())
}

/// The legend of the whole figure and what the axes mean, in the cell after the last panel.
fn legend_cell<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    data: &ChartData,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let font = ("sans-serif", 15).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let small = ("sans-serif", 13).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    let (x0, mut y) = (40, 40);
    for (label, mk) in legend(&data.points) {
        area.draw(&Polygon::new(marker_points(mk, (x0, y)), mk.color.filled())).map_err(e)?;
        area.draw(&Text::new(label, (x0 + 22, y), font.clone())).map_err(e)?;
        y += 25;
    }
    for a in [x0 - 13, x0 - 3, x0 + 7] {
        area.draw(&PathElement::new(vec![(a, y), (a + 6, y)], RGBColor(90, 90, 90).stroke_width(2))).map_err(e)?;
    }
    area.draw(&Text::new("Pareto frontier (none faster and more accurate)", (x0 + 22, y), font.clone())).map_err(e)?;
    y += 34;
    for note in [
        "Both axes log. Errors below 1e-17 (exact 0 included)",
        "are drawn at the bottom edge, 1e-17.",
        "Penetration panels: signed-distance error of overlapping",
        "pairs; a method with failures there is drawn at error 1.",
        "Data: speed_accuracy.json beside this chart (its \"source\" names the run).",
    ] {
        area.draw(&Text::new(note, (x0 - 12, y), small.clone())).map_err(e)?;
        y += 19;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
