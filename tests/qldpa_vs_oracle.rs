//! Property tests: QLDPA (cold, warm, unpruned) against the exhaustive face-pair oracle and the
//! optimality certificate, over random hulls and random rigid motions.
//! `LDM_TEST_SCALE=N` multiplies the case counts (run the long version in release mode).

mod common;

use common::{cases, check_pair, check_swap, pose};
use link_distance_monitor::geometry::{convex_hull, ContactStatus, ConvexPolyhedron};
use nalgebra::Point3;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn cloud(max_points: usize) -> impl Strategy<Value = Vec<[f64; 3]>> {
    // Points in an anisotropic box: ellipsoid-ish bodies, slabs and needles all appear.
    (prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 4..max_points), prop::array::uniform3(0.05f64..2.0))
        .prop_map(|(pts, scale)| pts.into_iter().map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]]).collect())
}

fn placement(spread: f64) -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
    (prop::array::uniform3(-spread..spread), prop::array::uniform3(-3.2f64..3.2))
}

fn run(name: &str, n: u32, max_points: usize, spread: f64) -> [usize; 5] {
    let mut runner = TestRunner::new(Config { cases: cases(n), failure_persistence: None, ..Config::default() });
    let counts = std::cell::RefCell::new([0usize; 5]);
    runner
        .run(
            &(cloud(max_points), cloud(max_points), placement(spread), placement(spread)),
            |(ca, cb, (ta, ra), (tb, rb))| {
                let (a, b) = (hull_of(&ca), hull_of(&cb));
                let (pa, pb) = (pose(ta, ra), pose(tb, rb));
                let checked = check_pair(&a, &pa, &b, &pb, 1e-12, name);
                check_swap(&a, &pa, &b, &pb, &checked.oracle, name);
                let k = match checked.oracle.status {
                    ContactStatus::Separated => 0,
                    ContactStatus::Touching => 1,
                    ContactStatus::Overlapping => 2,
                    ContactStatus::ContainedAInB => 3,
                    ContactStatus::ContainedBInA => 4,
                };
                counts.borrow_mut()[k] += 1;
                Ok(())
            },
        )
        .unwrap();
    let c = *counts.borrow();
    eprintln!("{name}: separated {}, touching {}, overlapping {}, A in B {}, B in A {}", c[0], c[1], c[2], c[3], c[4]);
    c
}

fn to_points(raw: &[[f64; 3]]) -> Vec<Point3<f64>> {
    raw.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect()
}

#[test]
fn random_hulls_far_apart_match_the_oracle() {
    let c = run("far", 6000, 24, 6.0);
    assert!(c[0] > 0);
}

#[test]
fn random_hulls_close_together_match_the_oracle() {
    // Small spread: many overlaps and containments as well as near misses.
    let c = run("close", 8000, 24, 1.2);
    assert!(c[0] > 0 && c[2] > 0, "the family must mix separated and overlapping pairs: {c:?}");
}

#[test]
fn random_larger_hulls_match_the_oracle() {
    run("large", 1500, 120, 3.0);
}

#[test]
fn random_tiny_point_sets_match_the_oracle() {
    // 4..6 points: tetrahedra, flat quads, and clouds that degenerate.
    run("tiny", 6000, 6, 2.0);
}

/// Moves B along the oracle's normal by the oracle's distance plus each of `past` (positive:
/// past contact, negative: short of it), checks every position against the oracle and the
/// certificate, and counts the oracle's statuses (separated, touching, overlapping, other).
/// `unit` is the length the shifts and the 1e-13 slack are measured in (the bodies' scale).
#[allow(clippy::too_many_arguments)]
fn bring_into_contact(
    a: &ConvexPolyhedron,
    b: &ConvexPolyhedron,
    pa: &nalgebra::Isometry3<f64>,
    pb: &nalgebra::Isometry3<f64>,
    past: &[f64],
    unit: f64,
    label: &str,
    seen: &std::cell::RefCell<[usize; 4]>,
) {
    use link_distance_monitor::geometry::exhaustive_distance;
    use nalgebra::{Isometry3, Translation3};
    let o = exhaustive_distance(a, pa, b, pb);
    if o.status != ContactStatus::Separated {
        return;
    }
    for (k, delta) in past.iter().map(|d| d * unit).enumerate() {
        let moved: Isometry3<f64> = Translation3::from(-o.normal * (o.distance + delta)) * pb;
        let c = check_pair(a, pa, b, &moved, 1e-12, &format!("{label} shift {k} ({delta:e} past contact)"));
        if delta < 0.0 {
            assert!(
                (c.qldpa.distance + delta).abs() < 1e-13 * unit,
                "{label}: gap of {:e} measured as {:e}",
                -delta,
                c.qldpa.distance
            );
            assert_eq!(c.qldpa.status, ContactStatus::Separated, "{label}");
        } else {
            // Moved past contact: the old witness points are now `delta` apart the other way, so
            // the distance is at most that (often an overlap, not always: sharp features can
            // slide past each other).
            assert!(
                c.qldpa.distance <= delta + 1e-13 * unit,
                "{label}: moved {delta:e} past contact, distance {:e}",
                c.qldpa.distance
            );
        }
        let idx = match c.oracle.status {
            ContactStatus::Separated => 0,
            ContactStatus::Touching => 1,
            ContactStatus::Overlapping => 2,
            _ => 3,
        };
        seen.borrow_mut()[idx] += 1;
    }
}

/// Prints what a contact family reached (the oracle's statuses) and returns the counts.
fn contact_family_report(name: &str, seen: &std::cell::RefCell<[usize; 4]>) -> [usize; 4] {
    let s = *seen.borrow();
    eprintln!("{name}: separated {}, touching {}, overlapping {}, other {}", s[0], s[1], s[2], s[3]);
    s
}

fn hull_of(cloud: &[[f64; 3]]) -> ConvexPolyhedron {
    convex_hull(&to_points(cloud)).expect("hull of a random cloud")
}

/// Random pairs moved along the oracle's normal until they touch, overlap by 1e-9, or leave a
/// gap of 1e-9: the configurations where tolerance-based methods return silent zeros.
#[test]
fn random_pairs_brought_into_contact() {
    let mut runner = TestRunner::new(Config { cases: cases(1500), failure_persistence: None, ..Config::default() });
    let seen = std::cell::RefCell::new([0usize; 4]);
    runner
        .run(&(cloud(20), cloud(20), placement(4.0), placement(4.0)), |(ca, cb, (ta, ra), (tb, rb))| {
            bring_into_contact(
                &hull_of(&ca),
                &hull_of(&cb),
                &pose(ta, ra),
                &pose(tb, rb),
                &[0.0, 1e-9, -1e-9],
                1.0,
                "contact",
                &seen,
            );
            Ok(())
        })
        .unwrap();
    let s = contact_family_report("contact family", &seen);
    assert!(s[1] > 0 && s[2] > 0);
}

/// Clouds of the shapes robot hulls and obstacles take and generic clouds rarely do: flat
/// (polygons), needle-thin, and snapped to a grid (exactly parallel faces and edges).
fn degenerate_cloud(max_points: usize) -> impl Strategy<Value = Vec<[f64; 3]>> {
    (
        prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 4..max_points),
        prop::array::uniform3(0.05f64..2.0),
        0usize..4,
    )
        .prop_map(|(pts, s, kind)| {
            pts.into_iter()
                .map(|p| match kind {
                    0 => [p[0] * s[0], p[1] * s[1], 0.0],
                    1 => [p[0] * s[0], p[1] * 1e-3, p[2] * 1e-3],
                    2 => [
                        (p[0] * 2.0).round() * 0.5 * s[0],
                        (p[1] * 2.0).round() * 0.5 * s[1],
                        (p[2] * 2.0).round() * 0.5 * s[2],
                    ],
                    _ => [p[0] * s[0], p[1] * s[1], p[2] * s[2]],
                })
                .collect()
        })
}

/// Half of the rotations are quarter turns about z, so that grid bodies meet face to face.
fn maybe_aligned_rotation() -> impl Strategy<Value = [f64; 3]> {
    (prop::array::uniform3(-3.2f64..3.2), 0u8..4, prop::bool::ANY).prop_map(|(r, k, aligned)| {
        if aligned {
            [0.0, 0.0, f64::from(k) * std::f64::consts::FRAC_PI_2]
        } else {
            r
        }
    })
}

/// The contact family of [`random_pairs_brought_into_contact`] (plus a 1e-6 overlap) on flat,
/// needle and grid-snapped bodies: where near-ties between feature pairs are the rule.
#[test]
fn random_degenerate_pairs_brought_into_contact() {
    let mut runner = TestRunner::new(Config { cases: cases(1500), failure_persistence: None, ..Config::default() });
    let seen = std::cell::RefCell::new([0usize; 4]);
    let strategy = (
        degenerate_cloud(40),
        degenerate_cloud(40),
        prop::array::uniform3(-4.0f64..4.0),
        maybe_aligned_rotation(),
        prop::array::uniform3(-4.0f64..4.0),
        maybe_aligned_rotation(),
    );
    runner
        .run(&strategy, |(ca, cb, ta, ra, tb, rb)| {
            bring_into_contact(
                &hull_of(&ca),
                &hull_of(&cb),
                &pose(ta, ra),
                &pose(tb, rb),
                &[0.0, 1e-9, -1e-9, 1e-6],
                1.0,
                "degenerate contact",
                &seen,
            );
            Ok(())
        })
        .unwrap();
    let s = contact_family_report("degenerate contact family", &seen);
    assert!(s[0] > 0 && s[1] > 0 && s[2] > 0, "the family must reach all three relations: {s:?}");
}

/// The generic and the contact families with every length scaled by 10^u, u in [-6, 6], and the
/// pair placed up to 20 sizes from the origin: every tolerance must be relative to the bodies,
/// from micro-parts in millimetres to buildings in micrometres.
#[test]
fn random_pairs_at_every_scale() {
    let mut runner = TestRunner::new(Config { cases: cases(1500), failure_persistence: None, ..Config::default() });
    let seen = std::cell::RefCell::new([0usize; 4]);
    let strategy =
        (cloud(20), cloud(20), placement(3.0), placement(3.0), -6.0f64..6.0, prop::array::uniform3(-20.0f64..20.0));
    runner
        .run(&strategy, |(ca, cb, (ta, ra), (tb, rb), u, c)| {
            let unit = 10f64.powf(u);
            let scaled = |cl: &[[f64; 3]]| cl.iter().map(|p| p.map(|x| x * unit)).collect::<Vec<_>>();
            let (ca, cb) = (scaled(&ca), scaled(&cb));
            let at = |t: [f64; 3]| [(t[0] + c[0]) * unit, (t[1] + c[1]) * unit, (t[2] + c[2]) * unit];
            let (pa, pb) = (pose(at(ta), ra), pose(at(tb), rb));
            let label = format!("scale 1e{u:.2}");
            let (a, b) = (hull_of(&ca), hull_of(&cb));
            let checked = check_pair(&a, &pa, &b, &pb, 1e-12, &label);
            check_swap(&a, &pa, &b, &pb, &checked.oracle, &label);
            bring_into_contact(&a, &b, &pa, &pb, &[0.0, 1e-9, -1e-9], unit, &label, &seen);
            Ok(())
        })
        .unwrap();
    let s = contact_family_report("contact family at every scale", &seen);
    assert!(s[0] > 0 && s[1] > 0 && s[2] > 0, "the family must reach all three relations: {s:?}");
}

/// A small random body inside a larger one (both orders), and just poking out of it.
#[test]
fn random_containment() {
    let mut runner = TestRunner::new(Config { cases: cases(2000), failure_persistence: None, ..Config::default() });
    let seen = std::cell::RefCell::new([0usize; 5]);
    runner
        .run(
            &(
                cloud(24),
                cloud(16),
                prop::array::uniform3(-0.05f64..0.05),
                prop::array::uniform3(-3.2f64..3.2),
                0.01f64..0.6,
            ),
            |(ca, cb, t, r, s)| {
                let big = convex_hull(&to_points(&ca)).expect("hull");
                let small_pts: Vec<[f64; 3]> = cb.iter().map(|p| [p[0] * s, p[1] * s, p[2] * s]).collect();
                let small = convex_hull(&to_points(&small_pts)).expect("hull");
                let c = *big.centroid();
                let p_small = pose([c.x + t[0], c.y + t[1], c.z + t[2]], r);
                let id = pose([0.0; 3], [0.0; 3]);
                let x = check_pair(&big, &id, &small, &p_small, 1e-12, "small in big");
                check_pair(&small, &p_small, &big, &id, 1e-12, "big around small");
                let idx = match x.oracle.status {
                    ContactStatus::ContainedBInA => 0,
                    ContactStatus::Overlapping => 1,
                    _ => 2,
                };
                seen.borrow_mut()[idx] += 1;
                Ok(())
            },
        )
        .unwrap();
    let s = *seen.borrow();
    eprintln!("containment family: contained {}, overlapping {}, other {}", s[0], s[1], s[2]);
    assert!(s[0] > 0 && s[1] > 0);
}
