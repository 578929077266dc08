//! The legend of the replay plot, drawn in its own column beside the plot area so it never
//! covers a curve: one row per entry, a sample of the line or mark and its label, long labels
//! wrapped at word boundaries to the column's width.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// What a legend row shows left of its label.
pub enum Sample {
    /// A pair's curve (solid, in its colour).
    Line(RGBAColor),
    /// The threshold (dashed black).
    Dashed,
    /// A shaded band (the overlap region).
    Band(RGBAColor),
    /// The dots on overlapping samples.
    Dot,
    /// The floor of the log axis, where values ≤ 0 are drawn.
    Floor,
}

/// One row of the legend.
pub struct Entry {
    pub sample: Sample,
    pub label: String,
}

const FONT_SIZE: u32 = 15;
const SAMPLE_W: i32 = 34;
const ROW_GAP: i32 = 8;

/// Draws `entries` top to bottom in `area` (pixel coordinates of the area), framed.
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[Entry],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (w, _) = area.dim_in_pixel();
    let style = ("sans-serif", FONT_SIZE).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Top));
    let (x0, text_x) = (8, 8 + SAMPLE_W + 8);
    let text_w = w as i32 - text_x - 10;
    let line_h = area.estimate_text_size("Ag", &style).map_err(e)?.1 as i32 + 3;
    let mut y = 20;
    let top = y - 8;
    for entry in entries {
        let lines = wrap(&entry.label, text_w, |s| area.estimate_text_size(s, &style).map_or(0, |d| d.0 as i32));
        let mid = y + line_h / 2 - 1;
        match &entry.sample {
            Sample::Line(c) => {
                area.draw(&PathElement::new(vec![(x0, mid), (x0 + SAMPLE_W, mid)], c.stroke_width(3))).map_err(e)?
            }
            Sample::Dashed => {
                for k in 0..3 {
                    let a = x0 + k * 13;
                    area.draw(&PathElement::new(vec![(a, mid), (a + 8, mid)], BLACK.stroke_width(2))).map_err(e)?;
                }
            }
            Sample::Band(c) => {
                area.draw(&Rectangle::new([(x0, mid - 7), (x0 + SAMPLE_W, mid + 7)], c.filled())).map_err(e)?
            }
            Sample::Dot => area.draw(&Circle::new((x0 + SAMPLE_W / 2, mid), 4, BLACK.filled())).map_err(e)?,
            Sample::Floor => {
                area.draw(&PathElement::new(vec![(x0, mid + 6), (x0 + SAMPLE_W, mid + 6)], BLACK.stroke_width(2)))
                    .map_err(e)?;
                area.draw(&Circle::new((x0 + SAMPLE_W / 2, mid + 6), 4, BLACK.filled())).map_err(e)?;
            }
        }
        for line in &lines {
            area.draw(&Text::new(line.clone(), (text_x, y), style.clone())).map_err(e)?;
            y += line_h;
        }
        y += ROW_GAP;
    }
    area.draw(&Rectangle::new([(2, top), (w as i32 - 4, y)], BLACK.stroke_width(1))).map_err(e)?;
    Ok(())
}

/// Splits `text` at its newlines, then at spaces into lines no wider than `width` by `measure`
/// (a word wider than the width gets a line of its own).
pub fn wrap(text: &str, width: i32, measure: impl Fn(&str) -> i32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for paragraph in text.split('\n') {
        let mut current = String::new();
        for word in paragraph.split(' ') {
            let candidate = if current.is_empty() { word.to_string() } else { format!("{current} {word}") };
            if !current.is_empty() && measure(&candidate) > width {
                lines.push(std::mem::replace(&mut current, word.to_string()));
            } else {
                current = candidate;
            }
        }
        lines.push(current);
    }
    lines
}
