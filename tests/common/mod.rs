//! Shared test support: compare every method against the exhaustive oracle and the certificate.
#![allow(dead_code)]

use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::{
    certify, exhaustive_distance, qldpa_distance, swap_distance, ContactStatus, ConvexPolyhedron, DistanceResult, Exit,
    QueryParams, WarmStart,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Number of cases for a property test: `default`, times `LDM_TEST_SCALE` when set (e.g.
/// `LDM_TEST_SCALE=20 cargo test --release` for the long run).
pub fn cases(default: u32) -> u32 {
    let scale: f64 = std::env::var("LDM_TEST_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    ((default as f64) * scale).max(1.0) as u32
}

pub fn pose(t: [f64; 3], axis_angle: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::from(axis_angle)),
    )
}

/// Length scale of a placed pair: what "relative to the bodies' size" means.
pub fn pair_scale(a: &ConvexPolyhedron, b: &ConvexPolyhedron) -> f64 {
    a.size().max(b.size()).max(a.magnitude()).max(b.magnitude())
}

#[derive(Debug)]
pub struct Checked {
    pub oracle: DistanceResult,
    pub qldpa: DistanceResult,
}

/// Runs QLDPA (cold and warm-started from the oracle's faces) and the oracle, and asserts:
/// agreement of distance to `rel_tol` relative to the pair's scale, same status, exact exit,
/// witness points consistent with the distance, and a holding certificate.
pub fn check_pair(
    a: &ConvexPolyhedron,
    pa: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: &Isometry3<f64>,
    rel_tol: f64,
    label: &str,
) -> Checked {
    let params = QueryParams::default();
    // The topology check on every body a test uses: closed, Euler, planar faces, outward
    // normals, convex (slack for long thin faces, whose normals carry more rounding).
    for (name, body) in [("A", a), ("B", b)] {
        if let Err(e) = body.validate(64.0) {
            panic!("{label}: body {name} fails the topology check: {e}");
        }
    }
    let oracle = exhaustive_distance(a, pa, b, pb);
    let scale = pair_scale(a, b) + pa.translation.vector.norm() + pb.translation.vector.norm();
    let tol = rel_tol * scale.max(1e-300);
    assert_result_sane(&oracle, scale, label, "oracle");
    let oc = certify(a, pa, b, pb, &oracle);
    assert!(oc.holds, "{label}: oracle certificate fails: {oc:?}\noracle={oracle:?}");

    let mut oracle_depth: Option<f64> = None;
    let mut results = vec![("qldpa", qldpa_distance(a, pa, b, pb, &params, None))];
    results.push(("qldpa-warm", qldpa_distance(a, pa, b, pb, &params, Some(WarmStart::from(&oracle)))));
    // The paper's own descent: full neighbour scans, no local slab proof.
    results.push(("qldpa-paper", qldpa_distance(a, pa, b, pb, &QueryParams::paper(), None)));
    for (name, r) in &results {
        assert_result_sane(r, scale, label, name);
        assert!(
            r.exit.is_exact(),
            "{label}: {name} ended inexactly ({:?}); oracle {:?}\n{r:?}",
            r.exit,
            oracle.distance
        );
        assert!(
            (r.distance - oracle.distance).abs() <= tol,
            "{label}: {name} distance {:e} vs oracle {:e} (diff {:e}, tol {:e})\n{name}={r:?}\noracle={oracle:?}",
            r.distance,
            oracle.distance,
            (r.distance - oracle.distance).abs(),
            tol
        );
        assert!(
            same_status(r.status, oracle.status),
            "{label}: {name} status {:?} vs oracle {:?} (distance {:e})\n{r:?}\noracle={oracle:?}",
            r.status,
            oracle.status,
            r.distance
        );
        let c = certify(a, pa, b, pb, r);
        assert!(c.holds, "{label}: {name} certificate fails: {c:?}\n{r:?}\noracle={oracle:?}");
        if r.status.penetrates() {
            let depth = oracle_depth.get_or_insert_with(|| exhaustive_depth(a, pa, b, pb).0);
            assert!(
                (r.signed_distance + *depth).abs() <= tol,
                "{label}: {name} signed distance {:e} vs oracle depth {:e} (diff {:e}, tol {tol:e})\n{r:?}",
                r.signed_distance,
                depth,
                (r.signed_distance + *depth).abs()
            );
        } else {
            assert_eq!(r.signed_distance, r.distance, "{label}: {name} signed distance of a non-penetrating status");
        }
    }
    Checked { oracle, qldpa: results[0].1 }
}

/// Statuses must agree exactly (both sides use the same rounding tolerance for "touching").
pub fn same_status(x: ContactStatus, y: ContactStatus) -> bool {
    x == y
}

/// No NaN, distance non-negative, |a - b| = distance for separated results (to 1e-12 of
/// `scale`, the pair's length scale: the witness points' coordinates carry rounding of that
/// size), unit normal.
pub fn assert_result_sane(r: &DistanceResult, scale: f64, label: &str, name: &str) {
    assert!(r.distance.is_finite() && r.distance >= 0.0, "{label}: {name} distance {:?}", r.distance);
    for p in [r.point_a, r.point_b] {
        assert!(p.coords.iter().all(|v| v.is_finite()), "{label}: {name} non-finite witness {p:?}");
    }
    assert!(r.normal.iter().all(|v| v.is_finite()), "{label}: {name} non-finite normal");
    match r.status {
        ContactStatus::Separated => {
            assert!(r.distance > 0.0, "{label}: {name} separated with zero distance");
            assert!((r.normal.norm() - 1.0).abs() < 1e-9, "{label}: {name} normal not unit: {:?}", r.normal);
            let d = (r.point_b - r.point_a).norm();
            assert!(
                (d - r.distance).abs() <= 1e-12 * scale,
                "{label}: {name} |a-b| {d} != distance {} (scale {scale:e})",
                r.distance
            );
        }
        ContactStatus::Overlapping | ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => {
            assert_eq!(r.distance, 0.0, "{label}: {name} positive distance for bodies that overlap");
            assert!(r.signed_distance <= 0.0, "{label}: {name} overlap with signed distance {}", r.signed_distance);
            assert!(r.depth.is_some(), "{label}: {name} overlap without depth bounds");
            assert!((r.normal.norm() - 1.0).abs() < 1e-9, "{label}: {name} overlap normal not unit: {:?}", r.normal);
            let rule = (r.point_b - r.point_a) - r.normal * r.signed_distance;
            assert!(
                rule.norm() <= 1e-12 * scale,
                "{label}: {name} point_b - point_a differs from signed_distance * normal by {:e}",
                rule.norm()
            );
        }
        ContactStatus::Touching => {
            assert!(
                (r.normal.norm() - 1.0).abs() < 1e-9,
                "{label}: {name} touching without a unit normal: {:?}",
                r.normal
            );
        }
    }
}

/// Also run the swap algorithm: never below the true distance, never flagged exact, and within
/// 1e-6 of it when its criterion ended the query (it stops on the step size, so on slow,
/// quasi-parallel cases its error exceeds EPS; measured worst on random pairs at EPS = 1e-10:
/// 4e-15, see docs/qldpa.md).
pub fn check_swap(
    a: &ConvexPolyhedron,
    pa: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: &Isometry3<f64>,
    oracle: &DistanceResult,
    label: &str,
) {
    let params = QueryParams { eps: 1e-10, ..QueryParams::default() };
    let r = swap_distance(a, pa, b, pb, &params);
    let scale = pair_scale(a, b) + pa.translation.vector.norm() + pb.translation.vector.norm();
    assert_result_sane(&r, scale, label, "sa");
    if oracle.status == ContactStatus::Separated {
        assert!(
            r.distance >= oracle.distance - 1e-12 * scale,
            "{label}: SA below the true distance: {} < {}",
            r.distance,
            oracle.distance
        );
        if r.exit == Exit::SwapConverged {
            assert!(!r.is_exact(), "{label}: SA result flagged exact");
            assert!(
                r.distance - oracle.distance <= 1e-6 * scale,
                "{label}: SA converged to {} but the distance is {}",
                r.distance,
                oracle.distance
            );
        }
    }
}

pub fn points(raw: &[[f64; 3]]) -> Vec<Point3<f64>> {
    raw.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect()
}
