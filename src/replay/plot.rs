//! Signed distance over time of the closest pairs, as SVG or PNG (by the file's extension). The
//! axis reaches below 0 when a pair overlapped: the overlap band (signed distance < 0, minus the
//! penetration depth) is shaded and labelled, and overlapping samples are marked with dots.

use std::path::Path;

use plotters::prelude::*;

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

/// Fill of the band below 0 (overlap).
const OVERLAP_FILL: RGBColor = RGBColor(255, 215, 215);
/// The legend entry of the overlap band.
pub const OVERLAP_LABEL: &str = "overlap: signed distance below 0 (minus the depth)";

/// The y range of the plot: from 0 (or 5 % below the deepest overlap) to 5 % above the largest
/// value and the threshold.
pub fn y_range(series: &[(String, Vec<(f64, f64)>)], threshold: f64) -> (f64, f64) {
    let values = || series.iter().flat_map(|s| s.1.iter().map(|p| p.1)).filter(|d| d.is_finite());
    let d_max = values().fold(threshold, f64::max).max(1e-3) * 1.05;
    let d_min = values().fold(0.0, f64::min);
    let d_min = if d_min < 0.0 { d_min - 0.05 * (d_max - d_min) } else { 0.0 };
    (d_min, d_max)
}

/// Draws the `count` closest pairs of `summary` (smallest signed distance first) to `path`, with
/// the threshold as a dashed line and, when a pair overlapped, the overlap band below 0.
pub fn plot_closest(summary: &ReplaySummary, count: usize, title: &str, path: &Path) -> Result<(), PlotError> {
    let p = path.display().to_string();
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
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
    let d = y_range(&series, summary.threshold);
    let size = (1000, 560);
    match ext.as_deref() {
        Some("svg") => {
            draw(SVGBackend::new(path, size).into_drawing_area(), title, &series, t_max, d, summary.threshold)
        }
        Some("png") => {
            draw(BitMapBackend::new(path, size).into_drawing_area(), title, &series, t_max, d, summary.threshold)
        }
        _ => return Err(PlotError::Extension { path: p }),
    }
    .map_err(|message| PlotError::Draw { path: p, message })
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
    t_max: f64,
    (d_min, d_max): (f64, f64),
    threshold: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, d_min..d_max)
        .map_err(|e| e.to_string())?;
    if d_min < 0.0 {
        chart
            .draw_series(std::iter::once(Rectangle::new([(0.0, d_min), (t_max, 0.0)], OVERLAP_FILL.filled())))
            .map_err(|e| e.to_string())?
            .label(OVERLAP_LABEL)
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], OVERLAP_FILL.filled()));
    }
    chart
        .configure_mesh()
        .x_desc("time since first update (s)")
        .y_desc("minimum signed distance (m)")
        .draw()
        .map_err(|e| e.to_string())?;
    if d_min < 0.0 {
        chart
            .draw_series(LineSeries::new(vec![(0.0, 0.0), (t_max, 0.0)], BLACK.stroke_width(1)))
            .map_err(|e| e.to_string())?;
    }
    for (k, (name, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        // Overlapping samples: dots on the line, so an overlap stands out even where it is brief.
        chart
            .draw_series(pts.iter().filter(|p| p.1 < 0.0).map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|e| e.to_string())?;
    }
    if threshold > 0.0 {
        let th = threshold;
        chart
            .draw_series(DashedLineSeries::new(vec![(0.0, th), (t_max, th)], 6, 4, BLACK.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(format!("threshold {th} m"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}
