//! Unit tests of the replay plot: the symlog transform and its ticks, the scale names, the axis
//! ranges and the drawing for each scale (legend outside the plot area, labels present).

use std::path::PathBuf;

use nalgebra::Point3;
use plotters::coord::ranged1d::Ranged;

use super::*;

/// A distance label read back as metres, independently of [`length_label`]'s code path.
fn parse_length(s: &str) -> f64 {
    if s == "0" {
        return 0.0;
    }
    let (num, unit) = s.split_once(' ').unwrap_or_else(|| panic!("no unit in {s:?}"));
    let (sign, num) = match num.strip_prefix('−') {
        Some(rest) => (-1.0, rest),
        None => (1.0, num),
    };
    let factor = match unit {
        "m" => 1.0,
        "cm" => 1e-2,
        "mm" => 1e-3,
        "µm" => 1e-6,
        "nm" => 1e-9,
        other => panic!("unknown unit {other:?} in {s:?}"),
    };
    sign * num.parse::<f64>().unwrap_or_else(|e| panic!("{s:?}: {e}")) * factor
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

/// Distances from -10 m to 10 m through every scale from 1 nm, both signs, and 0.
fn samples() -> Vec<f64> {
    let mut v: Vec<f64> = (-90..=10).map(|k| 10f64.powf(k as f64 / 10.0)).collect();
    v.extend([1e-3, 1e-3 * (1.0 + 1e-12), 1e-3 * (1.0 - 1e-12), 0.5e-3, 0.0]);
    let neg: Vec<f64> = v.iter().map(|x| -x).collect();
    v.extend(neg);
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

#[test]
fn symlog_is_odd_strictly_increasing_and_inverted_by_its_inverse() {
    let s = Symlog { c: 1e-3 };
    let v = samples();
    for w in v.windows(2) {
        assert!(s.forward(w[0]) < s.forward(w[1]), "not increasing between {} and {}", w[0], w[1]);
    }
    for &y in &v {
        assert_eq!(s.forward(-y), -s.forward(y), "not odd at {y}");
        assert!(close(s.inverse(s.forward(y)), y), "inverse(forward({y})) = {}", s.inverse(s.forward(y)));
    }
    // Continuous at the band's edges and one unit per decade beyond them.
    assert!(close(s.forward(1e-3), 1.0) && close(s.forward(1e-3 * (1.0 + 1e-12)), 1.0));
    assert!(close(s.forward(1e-2), 2.0) && close(s.forward(1.0), 4.0) && close(s.forward(-0.1), -3.0));
    assert!(close(s.forward(0.5e-3), 0.5), "linear inside the band");
}

#[test]
fn symlog_ticks_are_zero_the_band_edges_and_decades_with_honest_labels() {
    let axis = DistanceAxis::new(PlotScale::Symlog, -0.05, 1.5, 1e-3);
    let ticks = axis.ticks(10);
    let labels: Vec<String> = ticks.iter().map(|&v| length_label(v)).collect();
    assert_eq!(labels, ["−1 cm", "−1 mm", "0", "1 mm", "1 cm", "10 cm", "1 m"]);
    for (&t, l) in ticks.iter().zip(&labels) {
        assert!(close(parse_length(l), t), "label {l:?} at {t}");
    }
    // Each decade and the linear band take the same height: 0, 1 mm, 1 cm, 10 cm, 1 m evenly spaced.
    let px: Vec<i32> = [0.0, 1e-3, 1e-2, 0.1, 1.0].iter().map(|v| axis.map(v, (0, 10_000))).collect();
    let gaps: Vec<i32> = px.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(gaps.iter().all(|g| (g - gaps[0]).abs() <= 1 && *g > 0), "pixels {px:?}");
    // Minor lines lie strictly between and never repeat a tick.
    let minor = axis.minor_ticks(100);
    assert!(minor.contains(&0.002) && minor.contains(&-0.02) && minor.contains(&0.0002), "{minor:?}");
    assert!(minor.iter().all(|m| *m >= -0.05 && *m <= 1.5));
}

#[test]
fn a_millimetre_near_miss_is_visible_on_symlog_next_to_a_metre() {
    let series = vec![("a / b".to_string(), vec![(0.0, 1.1), (1.0, 1e-3)])];
    let height = 500;
    let at = |scale| {
        let axis = distance_axis(&series, 0.01, scale, default_linear_within(0.01));
        axis.map(&1e-3, (0, height)) - axis.map(&0.0f64.max(axis.range().start), (0, height))
    };
    assert!(at(PlotScale::Linear) <= 1, "linear: 1 mm is {} px above 0", at(PlotScale::Linear));
    assert!(at(PlotScale::Symlog) >= height / 5, "symlog: 1 mm only {} px above 0", at(PlotScale::Symlog));
}

#[test]
fn log_ticks_are_decades_above_a_floor_strictly_below_every_value() {
    let s = |d: &[f64]| vec![("p".to_string(), d.iter().enumerate().map(|(i, &v)| (i as f64, v)).collect())];
    assert_eq!(log_floor(&s(&[0.3, 1e-3]), 0.01), 1e-4, "a value on a decade is not drawn on the floor");
    assert_eq!(log_floor(&s(&[0.3, 0.000999]), 0.01), 1e-4);
    assert_eq!(log_floor(&s(&[0.3, 0.05, -0.02, 0.0]), 0.0), 0.01, "non-positive values do not set the floor");
    assert_eq!(log_floor(&s(&[0.3, 0.05]), 0.01), 1e-3, "the threshold is above the floor");
    assert_eq!(log_floor(&s(&[-0.02, 0.0]), 0.01), 1e-3, "no positive value: below the threshold");
    assert_eq!(log_floor(&s(&[-0.02, 0.0]), 0.0), 1e-3, "no positive value and no threshold: 1 mm");
    let axis = distance_axis(&s(&[1.1, 0.000999, -0.001]), 0.01, PlotScale::Log, 1e-3);
    assert_eq!(axis.range().start, 1e-4);
    let labels: Vec<String> = axis.ticks(10).iter().map(|&v| length_label(v)).collect();
    assert_eq!(labels, ["100 µm", "1 mm", "1 cm", "10 cm", "1 m"]);
    assert_eq!(axis.map(&-0.001, (0, 100)), axis.map(&1e-4, (0, 100)), "a value ≤ 0 is drawn at the floor");
}

#[test]
fn length_labels_read_back_as_the_value() {
    for (v, l) in [
        (1.0, "1 m"),
        (2.5, "2.5 m"),
        (0.1, "10 cm"),
        (0.01, "1 cm"),
        (0.0999, "9.99 cm"),
        (1e-3, "1 mm"),
        (-1e-3, "−1 mm"),
        (1e-4, "100 µm"),
        (1e-9, "1 nm"),
        (0.0, "0"),
    ] {
        assert_eq!(length_label(v), l);
        assert!(close(parse_length(l), v), "{l}");
    }
    assert_eq!(metre_label(0.30000000000000004), "0.3");
    assert_eq!(metre_label(-0.0), "0");
}

#[test]
fn scale_names_parse_print_and_match_the_command_line() {
    use clap::ValueEnum;
    assert_eq!(PlotScale::default(), PlotScale::Linear);
    for s in PlotScale::value_variants() {
        assert_eq!(s.to_string().parse::<PlotScale>(), Ok(*s));
        assert_eq!(s.to_possible_value().unwrap().get_name(), s.name());
    }
    let err = "logarithmic".parse::<PlotScale>().unwrap_err();
    assert!(err.contains("logarithmic") && err.contains("symlog"), "{err}");
    assert_eq!(default_linear_within(0.01), 1e-3);
    assert_eq!(default_linear_within(0.03), 1e-3);
    assert_eq!(default_linear_within(0.0), 1e-3);
}

/// Three pairs: one overlapping (down to -4 mm), a 1 mm near miss, one at metre scale.
fn summary() -> ReplaySummary {
    let names = [("table", "finger_left"), ("ball", "wrist"), ("base_link", "gripper")];
    let mut s = ReplaySummary::new(&names.map(|(a, b)| (a.to_string(), b.to_string())), 0.01);
    let curves: [fn(f64) -> f64; 3] =
        [|t| 0.5 * (t - 2.0).abs() - 0.004, |t| 1e-3 + 0.3 * (t - 5.0).powi(2), |t| 1.0 + 0.1 * t];
    for (p, f) in s.pairs.iter_mut().zip(curves) {
        p.envelope.points = (0..=100).map(|k| k as f64 * 0.1).map(|t| (t, f(t))).collect();
        let min = p.envelope.points.iter().map(|q| q.1).fold(f64::INFINITY, f64::min);
        p.min = Some((min.max(0.0), 0, Point3::origin(), Point3::origin()));
        p.min_signed = Some((min, 0));
    }
    s
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ldm-plot-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `x` of every `<text>` whose content is `label`.
fn text_x(doc: &roxmltree::Document, label: &str) -> Vec<f64> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text") && n.text().map(str::trim) == Some(label))
        .map(|n| n.attribute("x").unwrap().parse().unwrap())
        .collect()
}

#[test]
fn the_plot_draws_for_every_scale_with_its_legend_beside_the_curves() {
    let dir = scratch("scales");
    let plot_right = (1200 - LEGEND_WIDTH) as f64;
    for scale in [PlotScale::Linear, PlotScale::Symlog, PlotScale::Log] {
        let path = dir.join(format!("{scale}.svg"));
        plot_closest_with(&summary(), 3, "demo: closest pairs", &path, &PlotOptions { scale, linear_within: None })
            .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{scale}: not XML: {e}"));
        for name in ["table / finger_left", "ball / wrist", "base_link / gripper", "threshold 1 cm"] {
            let xs = text_x(&doc, name);
            assert!(xs.iter().any(|x| *x > plot_right), "{scale}: {name:?} not in the legend column: {xs:?}");
        }
        // Every curve point (stroke width 2, a pair's colour) lies left of the legend column.
        let curve_x: Vec<f64> = doc
            .descendants()
            .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke-width") == Some("2"))
            .filter(|n| n.attribute("stroke") != Some("#000000"))
            .flat_map(|n| {
                n.attribute("points")
                    .unwrap()
                    .split_whitespace()
                    .map(|p| p.split(',').next().unwrap().parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect();
        assert!(curve_x.len() >= 3 * 50, "{scale}: {} curve points", curve_x.len());
        assert!(curve_x.iter().all(|x| *x < plot_right), "{scale}: a curve reaches into the legend");
        assert!(text.contains("<circle"), "{scale}: no overlap dots");
        let (desc, band) = match scale {
            PlotScale::Linear => ("minimum signed distance (m)", true),
            PlotScale::Symlog => ("minimum signed distance: linear within ±1 mm, log beyond", true),
            PlotScale::Log => ("minimum signed distance, log (values ≤ 0 drawn at 100 µm)", false),
        };
        assert!(text.contains(desc), "{scale}: no axis description {desc:?}");
        assert_eq!(text.contains(OVERLAP_LABEL), band, "{scale}: overlap band legend");
        assert_eq!(text.contains(FLOOR_LABEL), !band, "{scale}: floor legend");
        assert_eq!(text.contains("drawn at the floor, 100 µm"), !band, "{scale}: floor legend");
    }
    // PNG too, by the extension.
    let png = dir.join("symlog.png");
    plot_closest_with(&summary(), 3, "t", &png, &PlotOptions { scale: PlotScale::Symlog, linear_within: Some(2e-3) })
        .unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 10_000, "{} bytes", bytes.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_options_and_extensions_are_refused_by_name() {
    let dir = scratch("bad");
    let path = dir.join("p.svg");
    for c in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let o = PlotOptions { scale: PlotScale::Symlog, linear_within: Some(c) };
        let err = plot_closest_with(&summary(), 3, "t", &path, &o).unwrap_err().to_string();
        assert!(err.contains("p.svg") && err.contains("half-width"), "{err}");
    }
    let err = plot_closest(&summary(), 3, "t", &dir.join("p.gif")).unwrap_err().to_string();
    assert!(err.contains("p.gif") && err.contains(".svg or .png"), "{err}");
    assert!(!path.exists(), "nothing written for refused options");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn legend_labels_wrap_at_words_and_newlines() {
    let measure = |s: &str| s.chars().count() as i32;
    assert_eq!(legend::wrap("a bb ccc dddd", 6, measure), ["a bb", "ccc", "dddd"]);
    assert_eq!(legend::wrap("one\ntwo three", 20, measure), ["one", "two three"]);
    assert_eq!(legend::wrap("unbreakable_word", 4, measure), ["unbreakable_word"]);
}
