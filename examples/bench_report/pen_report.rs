//! The penetration parts of `docs/benchmarks.md`: section 5, the penetration points of the
//! speed–accuracy chart, the penetration rows of the stability map and the penetration targets.

use super::*;
use link_distance_monitor::geometry::penetration::exhaustive_depth;

/// Per-step figures of the tracked overlap.
pub(crate) struct TrackRow {
    pub(crate) steps: usize,
    pub(crate) overlapping: usize,
    pub(crate) warm: f64,
    pub(crate) cold: f64,
    pub(crate) parry: f64,
    pub(crate) coal: f64,
}

fn worst(v: &[f64]) -> f64 {
    v.iter().cloned().fold(0.0, f64::max)
}

fn e(v: Option<&PenTally>) -> String {
    match v {
        Some(t) if !t.errors.is_empty() => format!("{:.1e}", worst(&t.errors)),
        _ => "–".into(),
    }
}

fn t_us(v: Option<&PenTally>) -> String {
    v.map_or("–".into(), |t| us(median(t.times.clone())))
}

/// The tallies of one method over a set of families, merged.
fn merged<'a>(fams: impl Iterator<Item = &'a PenFamilyResult>, m: Method) -> PenTally {
    let mut out = PenTally::default();
    for f in fams {
        if let Some(t) = f.per_method.get(&m) {
            out.cases += t.cases;
            out.wrong_depth += t.wrong_depth;
            out.wrong_dir += t.wrong_dir;
            out.failed += t.failed;
            out.errors.extend(&t.errors);
            out.times.extend(&t.times);
            out.polytope += t.polytope;
            out.scan += t.scan;
        }
    }
    out
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn penetration_section(
    pen: &[PenFamilyResult],
    track: &[Case],
    hulls: &Result<Vec<(String, ConvexPolyhedron)>, String>,
    quick: bool,
    coal: &CoalResults,
    coal_signed: &CoalSigned,
    md: &mut String,
) -> Option<TrackRow> {
    writeln!(md, "\n## 5. Penetration depth: overlapping and nested bodies\n").unwrap();
    writeln!(
        md,
        "Signed distance `sd` = distance when apart, minus the penetration depth when the interiors intersect, with the unit normal from A to B. \
QLDPA: `qldpa_distance` cold; *tracked*: warm-started (`WarmStart::from`, which carries the depth seed) from its result at B's pose one step earlier \
(B moved by 1e-3 L and turned by 1e-3 rad), as the node does between updates. parry3d-f64: `query::contact` with prediction L (GJK, then EPA when the shapes overlap). \
Coal: `coal.distance` (GJK, then EPA; GJK and EPA tolerance 1e-6, its defaults; Python call overhead included). \
Errors are |sd − sd_ref| / L with L the larger body size (or the coordinates' magnitude when larger: 1e6 in the offset family), over the results that did not fail (failures are counted in the stability rows, section 7). \
Reference: the exhaustive oracle (`exhaustive_distance` and `geometry::penetration::exhaustive_depth`, brute force over every face normal and edge-pair cross product) where E_A·E_B·V is affordable; \
else QLDPA's result accepted by `certify` (which re-derives the lower bound with its candidate scan when E_A·E_B ≤ 4e6, else uses the inner polytope's proven bound). \
Times are medians over the family's cases of each case's median. Depth exits: QLDPA cold results ended by the inner polytope / by the candidate scan.\n"
    )
    .unwrap();
    writeln!(md, "| family | N | reference | depth range | QLDPA µs | QLDPA tracked µs | parry3d-f64 EPA µs | Coal EPA µs | worst error QLDPA | QLDPA tracked | parry3d-f64 | Coal | depth exits |").unwrap();
    writeln!(md, "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|").unwrap();
    for f in pen {
        let g = |m: Method| f.per_method.get(&m);
        let cold = g(Method::QldpaCold);
        writeln!(
            md,
            "| {} | {} | {} | {:.0e} – {:.0e} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |",
            f.name,
            f.n,
            f.sources.join(", "),
            f.depth_range.0,
            f.depth_range.1,
            t_us(cold),
            t_us(g(Method::QldpaWarm)),
            t_us(g(Method::ParryEpa)),
            t_us(g(Method::Coal)),
            e(cold),
            e(g(Method::QldpaWarm)),
            e(g(Method::ParryEpa)),
            e(g(Method::Coal)),
            cold.map_or(0, |t| t.polytope),
            cold.map_or(0, |t| t.scan),
        )
        .unwrap();
    }
    writeln!(md, "\n(A negative depth in the range is a gap: the touching ±1e-9 family and pairs that stayed apart at rounding level.)").unwrap();

    // The tracked overlap.
    if track.is_empty() {
        let why = hulls.as_ref().err().cloned().unwrap_or_else(|| "link0/link5 placement not separated".into());
        writeln!(md, "\nTracked overlap not measured: {why}.").unwrap();
        return None;
    }
    let p = QueryParams::default();
    let reps = if quick { 1 } else { 20 };
    let mut warm_sd = Vec::new();
    let mut supports_warm = 0u64;
    let t0 = Instant::now();
    for rep in 0..reps {
        let mut warm: Option<WarmStart> = None;
        for c in track {
            let r = qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, warm);
            if rep == 0 {
                warm_sd.push(r.signed_distance);
                supports_warm += r.depth.map_or(0, |d| d.supports as u64);
            }
            warm = Some(WarmStart::from(&r));
        }
    }
    let steps = (reps * track.len()) as f64;
    let t_warm = t0.elapsed().as_nanos() as f64 / steps;
    let mut cold_sd = Vec::new();
    let mut supports_cold = 0u64;
    let t0 = Instant::now();
    for rep in 0..reps {
        for c in track {
            let r = black_box(qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, None));
            if rep == 0 {
                cold_sd.push(r.signed_distance);
                supports_cold += r.depth.map_or(0, |d| d.supports as u64);
            }
        }
    }
    let t_cold = t0.elapsed().as_nanos() as f64 / steps;
    let shapes = parry_shapes(&track[0]).expect("parry hulls");
    let prediction = track[0].scale();
    let mut parry_sd = Vec::new();
    let t0 = Instant::now();
    for rep in 0..reps {
        for c in track {
            let r = parry3d_f64::query::contact(&pose64(&c.pa), &shapes.a64, &pose64(&c.pb), &shapes.b64, prediction);
            if rep == 0 {
                parry_sd.push(r.ok().flatten().map_or(f64::NAN, |k| k.dist));
            }
        }
    }
    let t_parry = t0.elapsed().as_nanos() as f64 / steps;
    let t_coal = median(track.iter().filter_map(|c| coal.get(&c.id).map(|x| x.1)).collect());
    // Errors against the oracle at every step.
    let mut errs: BTreeMap<&str, (f64, usize)> = BTreeMap::new();
    let mut overlapping = 0;
    for (k, c) in track.iter().enumerate() {
        let o = exhaustive_distance(&c.a, &c.pa, &c.b, &c.pb);
        let sd_ref = if o.status.penetrates() {
            overlapping += 1;
            -exhaustive_depth(&c.a, &c.pa, &c.b, &c.pb).0
        } else {
            o.distance
        };
        let l = pen_scale(c);
        let coal_sd = coal_signed.get(&c.id).map_or(f64::NAN, |x| x.0);
        for (name, sd) in [("warm", warm_sd[k]), ("cold", cold_sd[k]), ("parry", parry_sd[k]), ("coal", coal_sd)] {
            let x = errs.entry(name).or_insert((0.0, 0));
            if sd.is_finite() {
                x.0 = x.0.max((sd - sd_ref).abs() / l);
            } else {
                x.1 += 1;
            }
        }
    }
    let n = track.len();
    let err = |k: &str| errs.get(k).map_or("–".into(), |(w, f)| format!("{w:.1e} ({f} failed)"));
    writeln!(
        md,
        "\n### Tracked overlap: Panda link0 and link5 hulls, {n} poses, overlap 0.1–3.9 mm while B slides 5 mm and turns\n"
    )
    .unwrap();
    writeln!(md, "{overlapping} of the {n} poses overlap (oracle). Warm: each step starts from the previous step's result (its faces and depth seed); cold: from scratch. Mean over {reps} passes.\n").unwrap();
    writeln!(md, "| method | µs per step | support queries per step | worst error / L (failures) |").unwrap();
    writeln!(md, "|---|---:|---:|---:|").unwrap();
    writeln!(
        md,
        "| QLDPA tracked (warm) | {} | {:.1} | {} |",
        us(t_warm),
        supports_warm as f64 / n as f64,
        err("warm")
    )
    .unwrap();
    writeln!(md, "| QLDPA cold | {} | {:.1} | {} |", us(t_cold), supports_cold as f64 / n as f64, err("cold")).unwrap();
    writeln!(md, "| parry3d-f64 EPA (cold) | {} | | {} |", us(t_parry), err("parry")).unwrap();
    writeln!(md, "| Coal EPA (Python, cold) | {} | | {} |", us(t_coal), err("coal")).unwrap();
    Some(TrackRow { steps: n, overlapping, warm: t_warm, cold: t_cold, parry: t_parry, coal: t_coal })
}

/// Penetration points of the speed–accuracy chart: robot-link families and the hard families.
pub(crate) fn pen_points(pen: &[PenFamilyResult], points: &mut Vec<(String, &'static str, f64, f64, f64)>) {
    for (group, robot) in [("penetration: robot links", true), ("penetration: hard families", false)] {
        if !pen.iter().any(|f| f.robot == robot) {
            continue;
        }
        for m in PEN_METHODS {
            let t = merged(pen.iter().filter(|f| f.robot == robot), m);
            if t.cases == 0 {
                continue;
            }
            let w = if t.failed > 0 { 1.0 } else { worst(&t.errors).min(1.0) };
            points.push((
                format!("{} (depth)", pen_name(m)),
                group,
                median(t.times.clone()),
                w,
                median(t.errors.clone()),
            ));
        }
    }
}

/// The penetration rows of the stability map.
pub(crate) fn pen_stability_rows(pen: &[PenFamilyResult], md: &mut String) {
    writeln!(md, "\n### Penetration rows\n").unwrap();
    writeln!(md, "Per family and method, out of N overlapping (or near-touching) cases: wrong depth (|sd − sd_ref| > 1e-9 L) / wrong direction (when the optimal direction is unique — no other candidate direction more than 1e-6 rad away reaches the depth within 1e-9 L, counted in *unique* — the normal's angle to the reference's exceeds 1e-6 rad; otherwise the depth achieved along the returned normal, h_A(n) + h_B(−n) by brute force, differs from the reference depth by > 1e-9 L) / NaN or failure (NaN, a panic, no contact reported for overlapping bodies, a hull the library cannot build, or for QLDPA an exit without proof). References as in section 5. Coal runs at the tolerance it uses for distances (GJK and EPA 1e-6, its defaults): its normals and near-touching depths are only that accurate by design, so most of its direction counts reflect that setting; parry3d-f64 has no tolerance parameter for `contact`.\n").unwrap();
    write!(md, "| family | N | unique |").unwrap();
    for m in PEN_METHODS {
        write!(md, " {} |", pen_name(m)).unwrap();
    }
    writeln!(md, "\n|---|---:|---:|---|---|---|---|").unwrap();
    for f in pen {
        write!(md, "| {} | {} | {} |", f.name, f.n, f.unique).unwrap();
        for m in PEN_METHODS {
            match f.per_method.get(&m) {
                Some(t) => write!(md, " {}/{}/{} |", t.wrong_depth, t.wrong_dir, t.failed).unwrap(),
                None => write!(md, " – |").unwrap(),
            }
        }
        writeln!(md).unwrap();
    }
    write!(
        md,
        "| **all** | {} | {} |",
        pen.iter().map(|f| f.n).sum::<usize>(),
        pen.iter().map(|f| f.unique).sum::<usize>()
    )
    .unwrap();
    for m in PEN_METHODS {
        let t = merged(pen.iter(), m);
        write!(md, " **{}/{}/{}** |", t.wrong_depth, t.wrong_dir, t.failed).unwrap();
    }
    writeln!(md).unwrap();
}

/// The penetration goals of issue 12, checked.
pub(crate) fn pen_targets(
    pen: &[PenFamilyResult],
    track: Option<&TrackRow>,
    coal_overhead: f64,
    findings: &[String],
    md: &mut String,
) {
    let robot = |m: Method| merged(pen.iter().filter(|f| f.robot), m);
    let (qc, qw, co, pa) =
        (robot(Method::QldpaCold), robot(Method::QldpaWarm), robot(Method::Coal), robot(Method::ParryEpa));
    if qc.cases > 0 {
        let (tc, tw, tco, tp) =
            (median(qc.times.clone()), median(qw.times.clone()), median(co.times.clone()), median(pa.times.clone()));
        writeln!(md, "- Penetration, robot-link hulls ({} overlapping Panda pairs), cold: QLDPA {} µs vs Coal EPA {} µs (Coal / QLDPA = {:.2}; Coal includes ~{:.0} ns of Python overhead, {} µs without it; target QLDPA ≤ Coal): {}; vs parry3d-f64 EPA {} µs ({:.2}).", qc.cases, us(tc), us(tco), tco / tc, coal_overhead, us(tco - coal_overhead), verdict(tc <= tco), us(tp), tp / tc).unwrap();
        writeln!(md, "- Penetration, robot-link hulls, tracked (warm from the previous pose): QLDPA {} µs vs Coal EPA {} µs (Coal / QLDPA = {:.2}; target \"well below\", taken as at most half of Coal's time): {}.", us(tw), us(tco), tco / tw, verdict(tw <= 0.5 * tco)).unwrap();
    } else {
        writeln!(md, "- Penetration on robot-link hulls: not measured (no robot meshes in this run): **not met**.")
            .unwrap();
    }
    if let Some(t) = track {
        writeln!(md, "- Tracked overlap (link0/link5, {} poses, {} overlapping): warm QLDPA {} µs per step vs cold {} µs ({:.1}×), parry3d-f64 EPA {} µs ({:.1}×), Coal EPA {} µs ({:.1}×; target well below Coal, at most half): {}.", t.steps, t.overlapping, us(t.warm), us(t.cold), t.cold / t.warm, us(t.parry), t.parry / t.warm, us(t.coal), t.coal / t.warm, verdict(t.warm <= 0.5 * t.coal)).unwrap();
    }
    let q = |m: Method| merged(pen.iter(), m);
    let (c, w) = (q(Method::QldpaCold), q(Method::QldpaWarm));
    let bad = c.wrong_depth + c.wrong_dir + c.failed + w.wrong_depth + w.wrong_dir + w.failed;
    let peers = |m: Method| {
        let t = q(m);
        t.wrong_depth + t.wrong_dir + t.failed
    };
    writeln!(md, "- Penetration failures (wrong depth, wrong direction, NaN or failure) over {} cases: QLDPA cold {}, tracked {} (target 0): {}; for comparison parry3d-f64 EPA {}, Coal EPA {}.", c.cases, c.wrong_depth + c.wrong_dir + c.failed, w.wrong_depth + w.wrong_dir + w.failed, verdict(bad == 0), peers(Method::ParryEpa), peers(Method::Coal)).unwrap();
    // Accuracy where the peers err.
    let mut erring = Vec::new();
    let mut worst_q: f64 = 0.0;
    for f in pen {
        let peer_bad = [Method::ParryEpa, Method::Coal]
            .iter()
            .any(|m| f.per_method.get(m).is_some_and(|t| t.wrong_depth + t.wrong_dir + t.failed > 0));
        if peer_bad {
            let wq = [Method::QldpaCold, Method::QldpaWarm]
                .iter()
                .filter_map(|m| f.per_method.get(m))
                .map(|t| if t.failed > 0 { f64::INFINITY } else { worst(&t.errors) })
                .fold(0.0, f64::max);
            worst_q = worst_q.max(wq);
            erring.push((f.name, wq));
        }
    }
    let over: Vec<String> = erring.iter().filter(|(_, w)| *w > 1e-12).map(|(n, w)| format!("{n}: {w:.1e}")).collect();
    writeln!(md, "- Penetration accuracy where the peers err ({} of {} families have a parry3d-f64 or Coal failure): QLDPA's worst error there {:.1e} · L (target ≤ 1e-12 · L): {}{}.", erring.len(), pen.len(), worst_q, verdict(worst_q <= 1e-12), if over.is_empty() { String::new() } else { format!(" (above 1e-12 in: {})", over.join("; ")) }).unwrap();
    if !findings.is_empty() {
        writeln!(md, "- {} penetration findings in this run (a QLDPA result wrong or unproven, or a reference that failed its certificate), written with reproducers to `$TMPDIR/ldm-bench/penetration_findings.md` (per-case figures of every method: `penetration_cases.csv` there).", findings.len()).unwrap();
    }
}
