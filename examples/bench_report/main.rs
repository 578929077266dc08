//! Regenerates `docs/benchmarks.md` and the speed–accuracy chart: QLDPA (cold and warm), the
//! swap algorithm, the exhaustive method, GJK from parry3d-f64 and parry3d (f32), and Coal (through
//! its Python bindings, `scripts/bench_coal.py`), all on the same cases in one run; and the
//! penetration depth of overlapping pairs against parry3d-f64's and Coal's EPA (`penetration.rs`).
//!
//!     cargo run --release --example bench_report            # full report (~10 min on 2 cores)
//!     cargo run --release --example bench_report -- --quick # CI: checks the harness runs
//!     cargo run --release --example bench_report -- --chart-only
//!         # redraws docs/speed_accuracy.svg/.png from docs/speed_accuracy.json (seconds)
//!
//! Times are medians of repeated batches on a shared machine: compare methods within a row
//! (same run, same cases), not across machines. No timing is asserted anywhere.

mod chart;
mod coal;
mod families;
mod gradients;
mod measure;
mod pen_report;
mod penetration;
mod report;
mod stability;

use crate::{coal::*, families::*, measure::*, pen_report::*, penetration::*, report::*, stability::*};
use link_distance_monitor::geometry::shapes::{e_polyhedron, icosahedron, ladder, parallelepiped, tetrahedron};
use link_distance_monitor::geometry::{
    certify, convex_hull, exhaustive_distance, qldpa_distance, swap_distance, ContactStatus, ConvexPolyhedron, Exit,
    QueryParams, WarmStart,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::hint::black_box;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    if std::env::args().any(|a| a == "--chart-only") {
        let json = docs.join("speed_accuracy.json");
        match chart::chart_only(&json, &docs) {
            Ok(n) => eprintln!("drew {n} points of {} into {}", json.display(), docs.display()),
            Err(e) => {
                eprintln!("error: chart not drawn: {e}");
                std::process::exit(1);
            }
        }
        return;
    }
    // The gradient-row section alone (seconds): docs/gradient_rows.md.
    let gradients_md =
        if quick { std::env::temp_dir().join("ldm-gradient-rows-quick.md") } else { docs.join("gradient_rows.md") };
    if std::env::args().any(|a| a == "--gradients") {
        std::fs::write(&gradients_md, gradients::gradient_report(quick)).expect("write the gradient report");
        eprintln!("wrote {}", gradients_md.display());
        return;
    }
    let out_md = if quick { std::env::temp_dir().join("ldm-benchmarks-quick.md") } else { docs.join("benchmarks.md") };
    let tmp = std::env::temp_dir().join("ldm-bench");
    std::fs::create_dir_all(&tmp).unwrap();
    let timer = if quick { Timer { repeat: 3, batch: 2 } } else { Timer { repeat: 15, batch: 20 } };
    let t_start = Instant::now();
    let progress = |msg: &str| eprintln!("[bench {:>5.0}s] {msg}", t_start.elapsed().as_secs_f64());

    progress("building cases");
    let paper = paper_cases(quick);
    let relpos = relative_position_cases();
    let robots = robot_cases(quick);
    let tracking = tracking_cases(quick);
    let stab = stability_families(quick);
    let hulls = robot_hulls();
    let pen_fams = penetration_families(quick, hulls.as_ref().ok().map(|h| h.as_slice()));
    let pen_track = hulls.as_ref().map(|h| tracked_overlap(quick, h)).unwrap_or_default();

    // Coal in one Python run over every case.
    let mut all: Vec<&Case> = Vec::new();
    for (_, _, cs) in &paper {
        all.extend(cs.iter());
    }
    for (_, cs) in &relpos {
        all.extend(cs.iter().map(|(_, c)| c));
    }
    if let Ok(r) = &robots {
        all.extend(r.iter());
    }
    all.extend(tracking.iter());
    for (_, cs) in &stab {
        all.extend(cs.iter());
    }
    for f in &pen_fams {
        all.extend(f.cases.iter().map(|pc| &pc.case));
    }
    all.extend(pen_track.iter());
    progress(&format!("running Coal on {} cases", all.len()));
    let (coal, coal_signed, coal_overhead, coal_note) = match run_coal(&all, quick, &tmp) {
        Ok((c, s, o)) => (c, s, o, String::new()),
        Err(e) => {
            eprintln!("warning: Coal not measured: {e}");
            (BTreeMap::new(), BTreeMap::new(), f64::NAN, format!("Coal was not measured in this run: {e}."))
        }
    };

    let methods = [Method::QldpaCold, Method::QldpaWarm, Method::Sa6, Method::ParryF64, Method::ParryF32, Method::Coal];
    let mut md = String::new();
    writeln!(md, "# Benchmarks\n").unwrap();
    writeln!(md, "Regenerate with `cargo run --release --example bench_report` (needs `bash scripts/setup-python.sh` for Coal and the robot meshes).\n").unwrap();
    writeln!(md, "Profiling notes, the improvements they led to and why the unmet targets are unmet: [performance.md](performance.md).\n").unwrap();
    writeln!(md, "- Machine: {}", machine()).unwrap();
    writeln!(
        md,
        "- Mode: {}; times are medians of {} batches of {} calls (cold queries unless marked warm), in µs.",
        if quick { "quick (harness check only)" } else { "full" },
        timer.repeat,
        timer.batch
    )
    .unwrap();
    writeln!(md, "- Errors are |d − d_ref| / body size; d_ref is the exhaustive oracle, or for the largest bodies QLDPA's result proven by its separating-slab certificate.").unwrap();
    writeln!(md, "- Coal: `coal.distance` on `coal.Convex` hulls, GJK tolerance 1e-6 (its default; EPA tolerance 1e-6 too, its default, for the penetration cases), timed from Python; the call overhead of a trivial bound call is {:.0} ns and is included in Coal's figures. {coal_note}\n", coal_overhead).unwrap();

    // Tables 1–2.
    progress("tables 1-2");
    let mut rows = Vec::new();
    for (name, n, cases) in &paper {
        let mut ms = methods.to_vec();
        if cases[0].a.num_faces() * cases[0].b.num_faces() <= 50_000 {
            ms.push(Method::Exhaustive);
        }
        rows.push(summarise(name.clone(), *n, cases, &ms, &timer, &coal));
        progress(&format!("  {name}"));
    }
    let cols = [
        Method::QldpaCold,
        Method::QldpaWarm,
        Method::Sa6,
        Method::Exhaustive,
        Method::ParryF64,
        Method::ParryF32,
        Method::Coal,
    ];
    writeln!(md, "## 1. The paper's Tables 1 and 2 (five relative positions each, one with the c = 10 body)\n")
        .unwrap();
    table(&rows, &cols, &mut md);

    // Tables 3–4.
    progress("tables 3-4");
    writeln!(md, "\n## 2. The paper's Tables 3 and 4: distance 1 down to 1e-4\n").unwrap();
    let mut relpos_ratio = Vec::new();
    for (name, seq) in &relpos {
        writeln!(md, "### {name}\n").unwrap();
        writeln!(
            md,
            "| distance | QLDPA µs | NDP | SA eps=1e-10 µs | SA iterations | parry3d-f64 µs | Coal µs | QLDPA error |"
        )
        .unwrap();
        writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|---:|").unwrap();
        let mut t_first = f64::NAN;
        let mut t_last = f64::NAN;
        for (d, c) in seq {
            let (reference, _) = reference(c);
            let r = measure(c, &[Method::QldpaCold, Method::Sa10, Method::ParryF64], &timer);
            let q = r[&Method::QldpaCold];
            let s = r[&Method::Sa10];
            let p = r.get(&Method::ParryF64).map_or(f64::NAN, |x| x.time_ns);
            let coal_t = coal.get(&c.id).map_or(f64::NAN, |x| x.1);
            if t_first.is_nan() {
                t_first = q.time_ns;
            }
            t_last = q.time_ns;
            writeln!(
                md,
                "| {d} | {} | {} | {} | {} | {} | {} | {:.1e} |",
                us(q.time_ns),
                q.work,
                us(s.time_ns),
                s.work,
                us(p),
                us(coal_t),
                (q.distance - reference).abs()
            )
            .unwrap();
        }
        relpos_ratio.push((name.clone(), t_last / t_first));
        writeln!(md).unwrap();
    }

    // Robot links.
    progress("robot links");
    writeln!(md, "## 3. Robot links: hulls of Panda collision meshes (example-robot-data) at nearby random poses\n")
        .unwrap();
    let robot_row = match &robots {
        Ok(cases) if !cases.is_empty() => {
            let nmin = cases.iter().map(|c| c.a.num_vertices().min(c.b.num_vertices())).min().unwrap();
            let nmax = cases.iter().map(|c| c.a.num_vertices().max(c.b.num_vertices())).max().unwrap();
            let row = summarise(
                format!("{} pairs, {nmin}–{nmax} hull vertices", cases.len()),
                0,
                cases,
                &methods,
                &timer,
                &coal,
            );
            table(std::slice::from_ref(&row), &methods, &mut md);
            Some(row)
        }
        Ok(_) => {
            writeln!(md, "No separated robot-link pairs were generated.").unwrap();
            None
        }
        Err(e) => {
            writeln!(md, "Robot meshes not available in this run: {e}.").unwrap();
            None
        }
    };

    // Tracking.
    progress("tracking");
    writeln!(
        md,
        "\n## 4. Tracking: E(23,10) and an icosahedron along a smooth trajectory ({} steps)\n",
        tracking.len()
    )
    .unwrap();
    let p = QueryParams::default();
    let mut warm: Option<WarmStart> = None;
    let t0 = Instant::now();
    let reps = if quick { 1 } else { 20 };
    let mut ndp_warm = 0u64;
    for _ in 0..reps {
        warm = None;
        for c in &tracking {
            let r = qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, warm);
            ndp_warm += r.stats.polygon_distances as u64;
            warm = Some(WarmStart::from(&r));
        }
    }
    let _ = warm;
    let steps = (reps * tracking.len()) as f64;
    let t_warm = t0.elapsed().as_nanos() as f64 / steps;
    let t0 = Instant::now();
    for _ in 0..reps {
        for c in &tracking {
            black_box(qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, None));
        }
    }
    let t_cold = t0.elapsed().as_nanos() as f64 / steps;
    let shapes = parry_shapes(&tracking[0]).expect("parry hulls");
    let t0 = Instant::now();
    for _ in 0..reps {
        for c in &tracking {
            black_box(parry3d_f64::query::distance(&pose64(&c.pa), &shapes.a64, &pose64(&c.pb), &shapes.b64).ok());
        }
    }
    let t_parry = t0.elapsed().as_nanos() as f64 / steps;
    let coal_track = median(tracking.iter().filter_map(|c| coal.get(&c.id).map(|x| x.1)).collect());
    writeln!(md, "| method | µs per step | polygon distances per step |").unwrap();
    writeln!(md, "|---|---:|---:|").unwrap();
    writeln!(md, "| QLDPA warm-started | {} | {:.1} |", us(t_warm), ndp_warm as f64 / steps).unwrap();
    writeln!(md, "| QLDPA cold | {} | |", us(t_cold)).unwrap();
    writeln!(md, "| parry3d-f64 GJK | {} | |", us(t_parry)).unwrap();
    writeln!(md, "| Coal (Python, cold) | {} | |", us(coal_track)).unwrap();

    // Penetration depth.
    progress("penetration");
    let mut findings: Vec<String> = Vec::new();
    let mut pen_csv = String::new();
    let pen = run_penetration(&pen_fams, &timer, &coal, &coal_signed, &mut findings, &mut pen_csv, &progress);
    std::fs::write(tmp.join("penetration_cases.csv"), &pen_csv).expect("write penetration_cases.csv");
    let pen_track_row = penetration_section(&pen, &pen_track, &hulls, quick, &coal, &coal_signed, &mut md);

    // Speed–accuracy chart.
    progress("speed-accuracy");
    let mut points: Vec<(String, &'static str, f64, f64, f64)> = Vec::new();
    let groups: Vec<(&'static str, Vec<Case>)> = {
        let small: Vec<Case> = paper.iter().filter(|(_, n, _)| *n <= 104).flat_map(|(_, _, c)| c.clone()).collect();
        let large: Vec<Case> = paper.iter().filter(|(_, n, _)| *n >= 4000).flat_map(|(_, _, c)| c.clone()).collect();
        let mut g = vec![("small bodies", small)];
        if let Ok(r) = &robots {
            g.push(("robot links", r.clone()));
        }
        if !large.is_empty() {
            g.push(("large bodies", large));
        }
        g
    };
    let sa_eps = [1e-4, 1e-6, 1e-8, 1e-10];
    for (group, cases) in &groups {
        let row = summarise(
            group.to_string(),
            0,
            cases,
            &[Method::QldpaCold, Method::ParryF64, Method::ParryF32, Method::Coal],
            &timer,
            &coal,
        );
        for (m, s) in &row.per_method {
            points.push((m.name().to_string(), group, s.time, s.worst_err, s.median_err));
        }
        for eps in sa_eps {
            let mut t = Vec::new();
            let mut e = Vec::new();
            for c in cases {
                let (reference, _) = reference(c);
                let sp = QueryParams { eps, ..p };
                let r = swap_distance(&c.a, &c.pa, &c.b, &c.pb, &sp);
                t.push(timer.time(|| {
                    black_box(swap_distance(&c.a, &c.pa, &c.b, &c.pb, &sp));
                }));
                e.push((r.distance - reference).abs() / c.scale());
            }
            points.push((
                format!("SA eps={eps:e}"),
                group,
                median(t),
                e.iter().cloned().fold(0.0, f64::max),
                median(e),
            ));
        }
    }
    pen_points(&pen, &mut points);
    writeln!(md, "\n## 6. Speed against accuracy\n").unwrap();
    writeln!(md, "Distance groups: separated pairs of sections 1–3. Penetration groups: the overlapping pairs of section 5 (signed-distance error; a method with failures in a group is drawn at worst error 1).\n").unwrap();
    writeln!(md, "{CHART_TEXT}\n").unwrap();
    writeln!(md, "![speed-accuracy](speed_accuracy.svg)\n").unwrap();
    writeln!(md, "| method | bodies | median µs | worst error | median error |").unwrap();
    writeln!(md, "|---|---|---:|---:|---:|").unwrap();
    for (m, g, t, w, me) in &points {
        writeln!(md, "| {m} | {g} | {} | {w:.1e} | {me:.1e} |", us(*t)).unwrap();
    }
    let chart_dir = if quick { tmp.clone() } else { docs.clone() };
    let chart_data = chart::ChartData {
        source: format!(
            "{} run of `cargo run --release --example bench_report`, {}; {}",
            if quick { "quick (harness check only)" } else { "full" },
            run_id(),
            machine()
        ),
        fields: chart::FIELDS.into(),
        points: points.iter().map(chart::ChartPoint::from_measured).collect(),
    };
    if let Err(e) = chart::save_and_draw(&chart_data, &chart_dir) {
        writeln!(md, "\n(chart not drawn: {e})").unwrap();
    }

    // Stability map.
    progress("stability map");
    let stab_methods = [Method::QldpaCold, Method::QldpaWarm, Method::Sa10, Method::ParryF64, Method::ParryF32];
    let map = stability(quick, &stab_methods, &coal);
    writeln!(md, "\n## 7. Stability map\n").unwrap();
    writeln!(md, "Per family and method: cases wrong beyond 1e-9 relative to the body size / NaN / panicked (caught; for Coal: cases it cannot take because its hull builder crashes the process) / iteration limit or inexact exit / 0 returned for separated bodies, out of N cases. The oracle is the exhaustive method.\n").unwrap();
    write!(md, "| family | N |").unwrap();
    let all_methods: Vec<Method> = stab_methods.iter().copied().chain(std::iter::once(Method::Coal)).collect();
    for m in &all_methods {
        write!(md, " {} |", m.name()).unwrap();
    }
    writeln!(md).unwrap();
    write!(md, "|---|---:|").unwrap();
    for _ in &all_methods {
        write!(md, "---|").unwrap();
    }
    writeln!(md).unwrap();
    let mut qldpa_failures = 0;
    for (family, row) in &map {
        let n = row.get(&Method::QldpaCold).map_or(0, |f| f.cases);
        write!(md, "| {family} | {n} |").unwrap();
        for m in &all_methods {
            match row.get(m) {
                Some(f) => {
                    if matches!(m, Method::QldpaCold | Method::QldpaWarm) {
                        qldpa_failures += f.wrong + f.nan + f.panicked + f.limit + f.silent_zero;
                    }
                    write!(md, " {}/{}/{}/{}/{} |", f.wrong, f.nan, f.panicked, f.limit, f.silent_zero).unwrap()
                }
                None => write!(md, " – |").unwrap(),
            }
        }
        writeln!(md).unwrap();
    }

    pen_stability_rows(&pen, &mut md);

    // Replay throughput.
    progress("replay throughput");
    writeln!(md, "\n## 8. Replay throughput on the fixture bags\n").unwrap();
    writeln!(md, "`link_distance replay`'s pipeline (decode CDR, TF buffer, QLDPA for every pair, summary) on the fixture bags of `tests/fixtures/bags` (written by `rosbags` with Pinocchio kinematics), in memory, no output bag; best of {} runs. Warm: each pair starts from the previous update's face pair (the node's default); cold: every query from scratch.\n", if quick { 1 } else { 5 }).unwrap();
    writeln!(
        md,
        "| bag | storage | updates | pairs | warm: updates/s | warm: pairs/s | cold: updates/s | warm / cold |"
    )
    .unwrap();
    writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|").unwrap();
    for row in replay_rows(quick) {
        match row {
            Ok((name, storage, updates, pairs, warm, cold)) => writeln!(
                md,
                "| {name} | {storage} | {updates} | {pairs} | {:.0} | {:.0} | {:.0} | {:.2} |",
                updates as f64 / warm,
                (updates * pairs) as f64 / warm,
                updates as f64 / cold,
                cold / warm
            )
            .unwrap(),
            Err(e) => writeln!(md, "| {e} | | | | | | | |").unwrap(),
        }
    }

    // Node latency: measured by its own harness (DDS, a private network namespace); quoted here.
    writeln!(md, "\n## 9. Node latency: /tf in, distances out (50 pairs at 1 kHz)\n").unwrap();
    writeln!(md, "Measured by `cargo run --release --example node_latency -- --rate 1000 --seconds 20 --repeat 3 --out docs/node_latency.md` (the real node runtime and a publisher over loopback DDS in a private network namespace); its result section is quoted from [node_latency.md](node_latency.md):\n").unwrap();
    match std::fs::read_to_string(docs.join("node_latency.md")) {
        Ok(text) => {
            let result = text
                .split("## Result")
                .nth(1)
                .and_then(|r| r.split("\n## ").next())
                .unwrap_or("(no result section found)");
            writeln!(md, "{}", result.trim()).unwrap();
        }
        Err(e) => writeln!(md, "(docs/node_latency.md not found: {e}; run the command above)").unwrap(),
    }

    progress("gradient rows");
    let gradient_text = gradients::gradient_report(quick);
    std::fs::write(&gradients_md, &gradient_text).expect("write the gradient report");
    writeln!(md, "\n## 10. Gradient rows: cost per pair\n").unwrap();
    writeln!(md, "Also written to [gradient_rows.md](gradient_rows.md) (`cargo run --release --example bench_report -- --gradients` measures this section alone); its result:\n").unwrap();
    writeln!(md, "{}", gradient_text.split("## Result").nth(1).unwrap_or("").trim()).unwrap();

    // Targets.
    writeln!(md, "\n## Targets\n").unwrap();
    let get = |row: &Row, m: Method| row.per_method.get(&m).map_or(f64::NAN, |s| s.time);
    if let Some(r) = &robot_row {
        let q = get(r, Method::QldpaCold);
        writeln!(md, "- Robot-link hulls, cold: QLDPA {} µs vs parry3d-f64 {} µs (ratio {:.2}): {}; vs Coal {} µs (ratio {:.2}, Coal includes ~{:.0} ns of Python overhead): {}.", us(q), us(get(r, Method::ParryF64)), ratio(get(r, Method::ParryF64), q), verdict(q < get(r, Method::ParryF64)), us(get(r, Method::Coal)), ratio(get(r, Method::Coal), q), coal_overhead, verdict(q <= get(r, Method::Coal))).unwrap();
    }
    let find = |label: &str| rows.iter().find(|r| r.label == label);
    if let (Some(big), Some(mid)) = (find("E(1203,10)"), find("E(53,10)")) {
        let (qb, qm, pb) = (get(big, Method::QldpaCold), get(mid, Method::QldpaCold), get(big, Method::ParryF64));
        writeln!(
            md,
            "- E-polyhedra at N = 24 024: QLDPA {} µs vs parry3d-f64 {} µs, {:.1}× faster (target 10×): {}.",
            us(qb),
            us(pb),
            pb / qb,
            verdict(pb / qb >= 10.0)
        )
        .unwrap();
        writeln!(
            md,
            "- Growth N = 1 024 → 24 024: QLDPA {:.2}× (target ≤ 3×; the paper measured 3.6×): {}.",
            qb / qm,
            verdict(qb / qm <= 3.0)
        )
        .unwrap();
    }
    for (name, r) in &relpos_ratio {
        writeln!(md, "- Distance 1 → 1e-4, {name}: QLDPA time ratio {r:.2} (target ≤ 1.2): {}.", verdict(*r <= 1.2))
            .unwrap();
    }
    writeln!(md, "- Tracking: warm-started QLDPA {:.1}× faster than cold and {:.1}× faster than parry3d-f64 (target 3× each): {}.", t_cold / t_warm, t_parry / t_warm, verdict(t_cold / t_warm >= 3.0 && t_parry / t_warm >= 3.0)).unwrap();
    writeln!(
        md,
        "- Accuracy: QLDPA failures in the stability map: {qldpa_failures} (target 0): {}.",
        verdict(qldpa_failures == 0)
    )
    .unwrap();
    pen_targets(&pen, pen_track_row.as_ref(), coal_overhead, &findings, &mut md);
    writeln!(md, "\nTotal run time: {:.0} s.", t_start.elapsed().as_secs_f64()).unwrap();
    let findings_path = tmp.join("penetration_findings.md");
    std::fs::write(&findings_path, findings.join("\n\n")).expect("write findings");
    if !findings.is_empty() {
        eprintln!(
            "warning: {} penetration findings (QLDPA wrong or failed, or a reference not certified): {}",
            findings.len(),
            findings_path.display()
        );
    }

    std::fs::write(&out_md, &md).expect("write report");
    progress(&format!("wrote {}", out_md.display()));
}

/// What section 6 says about its chart and how to redraw it.
const CHART_TEXT: &str = "One panel per group, both axes log (zero errors drawn at the bottom edge, 1e-17); each method has one marker shape and colour in every panel; the dashed staircase is the panel's Pareto frontier (the points no other method beats on both time and error). The points are saved in [speed_accuracy.json](speed_accuracy.json) (its `source` names the run), and `cargo run --release --example bench_report -- --chart-only` redraws `speed_accuracy.svg`/`.png` from that file alone in seconds; a full run (`cargo run --release --example bench_report`) measures and redraws everything.";

/// The commit and time of this run, for the chart's data file: `commit abc1234 (uncommitted
/// changes), 2026-12-17T06:00Z`.
fn run_id() -> String {
    let out = |args: &[&str]| {
        Command::new(args[0])
            .args(&args[1..])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = out(&["git", "rev-parse", "--short", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = out(&["git", "status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let when = out(&["date", "-u", "+%Y-%m-%dT%H:%MZ"]).unwrap_or_else(|| "unknown time".into());
    format!("commit {commit}{}, {when}", if dirty { " (uncommitted changes)" } else { "" })
}
