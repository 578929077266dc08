//! Distance over time of the closest pairs, as SVG or PNG (by the file's extension).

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

/// Draws the `count` closest pairs of `summary` to `path`, with the threshold as a dashed line.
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
    let d_max = series.iter().flat_map(|s| s.1.iter().map(|p| p.1)).fold(summary.threshold, f64::max).max(1e-3) * 1.05;
    let size = (1000, 560);
    match ext.as_deref() {
        Some("svg") => {
            draw(SVGBackend::new(path, size).into_drawing_area(), title, &series, t_max, d_max, summary.threshold)
        }
        Some("png") => {
            draw(BitMapBackend::new(path, size).into_drawing_area(), title, &series, t_max, d_max, summary.threshold)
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
    d_max: f64,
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
        .build_cartesian_2d(0.0..t_max, 0.0..d_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time since first update (s)")
        .y_desc("minimum distance (m)")
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, (name, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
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
