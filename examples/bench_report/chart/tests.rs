//! Tests of the speed–accuracy chart: its data file round-trips, `--chart-only` redraws from it
//! alone, the committed data file holds the numbers of the committed report's table, every
//! method has its own marker, and the Pareto frontier.

use std::path::{Path, PathBuf};

use super::*;
use crate::report::us;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ldm-chart-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn point(method: &str, group: &str, t: f64, worst: f64) -> ChartPoint {
    ChartPoint {
        method: method.into(),
        group: group.into(),
        median_time_us: Some(t),
        worst_error: Some(worst),
        median_error: Some(worst / 10.0),
    }
}

fn sample() -> ChartData {
    ChartData {
        source: "test data".into(),
        fields: FIELDS.into(),
        points: vec![
            point("QLDPA", "small bodies", 1.68, 6.5e-17),
            point("parry3d-f64 GJK", "small bodies", 0.9, 1.1e-15),
            point("SA eps=1e-4", "small bodies", 1.43, 7.2e-10),
            point("QLDPA", "large bodies", 2.83, 0.0),
            point("Coal (Python)", "large bodies", 27.1, 7.6e-7),
            ChartPoint { median_time_us: None, ..point("parry3d (f32) GJK", "large bodies", 1.0, 1.0) },
            point("QLDPA tracked (depth)", "penetration: robot links", 5.0, 6.2e-16),
        ],
    }
}

#[test]
fn the_data_file_round_trips_and_keeps_not_measured_as_null() {
    let data = sample();
    let text = serde_json::to_string_pretty(&data).unwrap();
    assert!(text.contains("\"median_time_us\": null"), "{text}");
    let back: ChartData = serde_json::from_str(&text).unwrap();
    // serde_json's default float parser may land one ulp off the written shortest form.
    let same = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(x), Some(y)) => (x - y).abs() <= 4e-16 * x.abs().max(y.abs()),
        (x, y) => x == y,
    };
    assert_eq!((&back.source, &back.fields, back.points.len()), (&data.source, &data.fields, data.points.len()));
    for (b, d) in back.points.iter().zip(&data.points) {
        assert_eq!((&b.method, &b.group), (&d.method, &d.group));
        assert!(same(b.median_time_us, d.median_time_us), "{b:?} {d:?}");
        assert!(same(b.worst_error, d.worst_error) && same(b.median_error, d.median_error), "{b:?} {d:?}");
    }
    // From the report's tuple: ns to µs, NaN (not measured) to null.
    let p = ChartPoint::from_measured(&("Coal (Python)".into(), "robot links", 4490.0, f64::NAN, 1.2e-16));
    assert_eq!((p.median_time_us, p.worst_error, p.median_error), (Some(4.49), None, Some(1.2e-16)));
}

/// `x`, `y` of every `<text>` whose content is `label`.
fn text_at(svg: &str, label: &str) -> Vec<(f64, f64)> {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("text") && n.text().map(str::trim) == Some(label))
        .map(|n| (n.attribute("x").unwrap().parse().unwrap(), n.attribute("y").unwrap().parse().unwrap()))
        .collect()
}

#[test]
fn chart_only_redraws_from_the_data_file_alone() {
    let dir = scratch("only");
    let json = dir.join("speed_accuracy.json");
    save_and_draw(&sample(), &dir).unwrap();
    let first = std::fs::read_to_string(dir.join("speed_accuracy.svg")).unwrap();
    std::fs::remove_file(dir.join("speed_accuracy.svg")).unwrap();
    std::fs::remove_file(dir.join("speed_accuracy.png")).unwrap();
    assert_eq!(chart_only(&json, &dir), Ok(sample().points.len()));
    let svg = std::fs::read_to_string(dir.join("speed_accuracy.svg")).unwrap();
    assert_eq!(svg, first, "redrawn from the file: the same chart");
    let png = std::fs::read(dir.join("speed_accuracy.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000);
    // Three groups: three panels and the legend in the fourth cell (second row, right column).
    let (w, h) = (1000.0, 60.0 + 390.0 * 2.0);
    for g in ["small bodies", "large bodies", "penetration: robot links"] {
        assert_eq!(text_at(&svg, g).len(), 1, "panel title {g:?}");
    }
    for label in
        ["QLDPA (cold)", "parry3d-f64 (GJK; EPA for depth)", "swap algorithm eps=1e-4", "QLDPA tracked (warm; depth)"]
    {
        let at = text_at(&svg, label);
        assert_eq!(at.len(), 1, "one legend entry {label:?}");
        assert!(at[0].0 > w / 2.0 && at[0].1 > (h + 60.0) / 2.0, "{label:?} at {at:?}: not in the legend cell");
    }
    assert!(text_at(&svg, "parry3d (f32) GJK").is_empty(), "a method never measured has no legend entry");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn chart_only_names_a_missing_or_empty_data_file() {
    let dir = scratch("bad");
    let missing = dir.join("nope.json");
    let err = chart_only(&missing, &dir).unwrap_err();
    assert!(err.contains("nope.json"), "{err}");
    let empty = dir.join("empty.json");
    std::fs::write(&empty, serde_json::to_string(&ChartData { points: vec![], ..sample() }).unwrap()).unwrap();
    let err = chart_only(&empty, &dir).unwrap_err();
    assert!(err.contains("empty.json") && err.contains("no points"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The rows of the table of section 6 of a benchmarks.md: method, group, median µs, worst, median.
fn section6_rows(md: &str) -> Vec<[String; 5]> {
    let section = md.split("## 6. Speed against accuracy").nth(1).unwrap().split("\n## ").next().unwrap();
    section
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method"))
        .map(|l| {
            let c: Vec<String> = l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect();
            [c[0].clone(), c[1].clone(), c[2].clone(), c[3].clone(), c[4].clone()]
        })
        .collect()
}

#[test]
fn the_committed_data_file_holds_the_numbers_of_the_committed_report() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let data: ChartData =
        serde_json::from_str(&std::fs::read_to_string(docs.join("speed_accuracy.json")).unwrap()).unwrap();
    let rows = section6_rows(&std::fs::read_to_string(docs.join("benchmarks.md")).unwrap());
    assert!(rows.len() >= 20, "{} rows in the table", rows.len());
    let from_json: Vec<[String; 5]> = data
        .points
        .iter()
        .map(|p| {
            let e = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:.1e}"));
            [
                p.method.clone(),
                p.group.clone(),
                us(p.median_time_us.map_or(f64::NAN, |t| t * 1000.0)),
                e(p.worst_error),
                e(p.median_error),
            ]
        })
        .collect();
    assert_eq!(from_json, rows);
    assert!(!data.source.is_empty());
}

#[test]
fn every_method_of_the_report_has_its_own_marker() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let rows = section6_rows(&std::fs::read_to_string(docs.join("benchmarks.md")).unwrap());
    for r in &rows {
        assert!(marker_of(&r[0]).is_some(), "no marker for {:?}", r[0]);
    }
    for (i, a) in STYLES.iter().enumerate() {
        for b in &STYLES[i + 1..] {
            let same = a.marker.color == b.marker.color && a.marker.corners == b.marker.corners;
            assert!(!same, "{} and {} look alike", a.label, b.label);
        }
    }
    let unknown = legend(&[point("new method", "g", 1.0, 1e-3)]);
    assert_eq!(unknown.len(), 1);
    assert_eq!(unknown[0].0, "new method", "an unknown method is drawn under its own name");
}

#[test]
fn the_pareto_frontier_keeps_only_the_points_nothing_beats() {
    let pts = [(1.0, 1e-6), (2.0, 1e-15), (1.5, 1e-10), (3.0, 1e-10), (2.0, 1e-12), (0.5, 1e-2), (0.5, 1e-3)];
    assert_eq!(pareto(&pts), [(0.5, 1e-3), (1.0, 1e-6), (1.5, 1e-10), (2.0, 1e-15)]);
    assert_eq!(pareto(&[(1.0, 1e-17), (1.0, 1e-17)]), [(1.0, 1e-17)], "ties are one point");
}

#[test]
fn time_ticks_get_finer_as_the_range_narrows() {
    assert_eq!(time_ticks(3.1, 19.3), [4.0, 5.0, 6.0, 8.0, 10.0, 15.0]);
    assert_eq!(time_ticks(0.55, 6.5), [0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(time_ticks(0.53, 6.7), [1.0, 2.0, 3.0, 5.0]);
    assert_eq!(time_ticks(0.5, 17.0), [0.5, 1.0, 2.0, 3.0, 5.0, 10.0]);
    assert_eq!(time_ticks(1.7, 272.0), [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0]);
    assert_eq!(time_ticks(0.5, 5000.0), [1.0, 10.0, 100.0, 1000.0]);
}
