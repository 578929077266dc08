//! Property tests: QLDPA (cold, warm, unpruned) against the exhaustive face-pair oracle and the
//! optimality certificate, over random hulls and random rigid motions.
//! `LDM_TEST_SCALE=N` multiplies the case counts (run the long version in release mode).

mod common;

use common::{cases, check_pair, check_swap, pose};
use link_distance_monitor::geometry::{convex_hull, ContactStatus};
use nalgebra::Point3;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn cloud(max_points: usize) -> impl Strategy<Value = Vec<[f64; 3]>> {
    // Points in an anisotropic box: ellipsoid-ish bodies, slabs and needles all appear.
    (prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 4..max_points), prop::array::uniform3(0.05f64..2.0)).prop_map(
        |(pts, scale)| pts.into_iter().map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]]).collect(),
    )
}

fn placement(spread: f64) -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
    (prop::array::uniform3(-spread..spread), prop::array::uniform3(-3.2f64..3.2))
}

fn run(name: &str, n: u32, max_points: usize, spread: f64) -> [usize; 5] {
    let mut runner = TestRunner::new(Config { cases: cases(n), failure_persistence: None, ..Config::default() });
    let counts = std::cell::RefCell::new([0usize; 5]);
    runner
        .run(&(cloud(max_points), cloud(max_points), placement(spread), placement(spread)), |(ca, cb, (ta, ra), (tb, rb))| {
            let a = convex_hull(&to_points(&ca)).expect("hull of a random cloud");
            let b = convex_hull(&to_points(&cb)).expect("hull of a random cloud");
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
        })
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
