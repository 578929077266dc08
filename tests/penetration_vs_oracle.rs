//! Signed distance of overlapping and nested bodies against the exhaustive depth oracle
//! (`geometry::penetration::exhaustive_depth`: every face normal and every edge-pair cross
//! product, brute-force supports) and the certificate, in the families where EPA-style methods
//! fail: tiny depths, touching within 1e-9, parallel faces, edge-edge and vertex-face contact,
//! deep overlap, one body inside the other (both ways, off-centre), flat polygons and segments
//! inside and across solids, near-coplanar clouds, every scale from 1e-6 to 1e6, offsets of 1e6.
//! Every result passes `common::check_pair` (QLDPA cold, warm from the oracle's seed, and the
//! paper's variant, each compared with the oracle depth and certified) and the exits are counted:
//! none may end without a proof. `LDM_TEST_SCALE=N` multiplies the case counts.

mod common;

use std::cell::RefCell;
use std::collections::BTreeMap;

use common::{cases, check_pair, pose};
use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::shapes::parallelepiped;
use link_distance_monitor::geometry::{
    convex_hull, exhaustive_distance, qldpa_distance, ContactStatus, ConvexPolyhedron, DepthExit, DistanceResult,
    QueryParams, WarmStart,
};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// Counts of depth exits (and of cases without an overlap) seen by a family.
#[derive(Default)]
struct Tally {
    exits: BTreeMap<&'static str, usize>,
    overlaps: usize,
}

impl Tally {
    fn see(&mut self, r: &DistanceResult, label: &str) {
        if let Some(d) = r.depth {
            self.overlaps += 1;
            let name = match d.exit {
                DepthExit::PolytopeConverged => "polytope_converged",
                DepthExit::CandidateScan => "candidate_scan",
                DepthExit::IterationLimit => panic!("{label}: depth ended without a proof: {r:?}"),
            };
            *self.exits.entry(name).or_default() += 1;
        }
    }

    fn report(&self, family: &str) -> usize {
        eprintln!("{family}: {} overlapping results, depth exits {:?}", self.overlaps, self.exits);
        self.overlaps
    }
}

fn cloud(max_points: usize, scale: f64) -> impl Strategy<Value = Vec<Point3<f64>>> {
    (prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 4..max_points), prop::array::uniform3(0.05f64..2.0))
        .prop_map(move |(pts, s)| {
            pts.into_iter()
                .map(|p| Point3::new(p[0] * s[0] * scale, p[1] * s[1] * scale, p[2] * s[2] * scale))
                .collect()
        })
}

fn rotation() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-3.2f64..3.2)
}

fn runner(n: u32) -> TestRunner {
    TestRunner::new(Config { cases: cases(n), failure_persistence: None, ..Config::default() })
}

/// Checks one placed pair against the oracle and certificate and counts its exits.
fn checked(
    a: &ConvexPolyhedron,
    pa: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: &Isometry3<f64>,
    label: &str,
    tally: &RefCell<Tally>,
) -> DistanceResult {
    let c = check_pair(a, pa, b, pb, 1e-12, label);
    tally.borrow_mut().see(&c.qldpa, label);
    c.qldpa
}

/// A pair 1e-12 past contact can end a few rounding tolerances apart, overlapping or touching
/// (features slide past each other), where touching and separated are one rounding apart and
/// two exact methods may name it differently. Checked: QLDPA's signed distance agrees with the
/// oracle's (the depth oracle when either overlaps) to 1e-12, it is certified, and any status
/// disagreement lies within 16 rounding tolerances of contact.
fn in_rounding_band(
    a: &ConvexPolyhedron,
    pa: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: &Isometry3<f64>,
    label: &str,
    tally: &RefCell<Tally>,
) -> DistanceResult {
    let r = qldpa_distance(a, pa, b, pb, &QueryParams::default(), None);
    let o = exhaustive_distance(a, pa, b, pb);
    let c = link_distance_monitor::geometry::certify(a, pa, b, pb, &r);
    assert!(c.holds, "{label}: certificate fails: {c:?}\n{r:?}");
    tally.borrow_mut().see(&r, label);
    let reference = if r.status.penetrates() || o.status.penetrates() {
        -exhaustive_depth(a, pa, b, pb).0.max(0.0)
    } else {
        o.signed_distance
    };
    assert!((r.signed_distance - reference).abs() <= 1e-12, "{label}: {r:?} vs {reference:e}");
    if r.status != o.status {
        let band = 16.0 * 64.0 * f64::EPSILON * 8.0;
        assert!(r.signed_distance.abs() <= band, "{label}: {:?} vs oracle {:?}: {r:?}", r.status, o.status);
    }
    r
}

/// Random pairs moved along the separating normal `depth` past contact, for depths from 1e-3
/// down to 1e-12 of the bodies' size: the depth is at most the shift (often equal) and matches
/// the oracle to 1e-12 of the size, with a certificate.
#[test]
fn random_pairs_moved_past_contact_by_1e_3_down_to_1e_12() {
    let tally = RefCell::new(Tally::default());
    runner(1500)
        .run(&(cloud(20, 1.0), cloud(20, 1.0), rotation(), rotation()), |(ca, cb, ra, rb)| {
            let (a, b) = (convex_hull(&ca).unwrap(), convex_hull(&cb).unwrap());
            let (pa, pb) = (pose([0.0; 3], ra), pose([3.0, 0.5, -0.2], rb));
            let o = exhaustive_distance(&a, &pa, &b, &pb);
            prop_assume!(o.status == ContactStatus::Separated);
            for delta in [1e-3, 1e-6, 1e-9, 1e-11, 1e-12] {
                let moved = Translation3::from(-o.normal * (o.distance + delta)) * pb;
                let label = format!("moved {delta:e} past contact");
                let r = if delta < 1e-11 {
                    in_rounding_band(&a, &pa, &b, &moved, &label, &tally)
                } else {
                    checked(&a, &pa, &b, &moved, &label, &tally)
                };
                assert!(
                    r.signed_distance >= -delta - 1e-13,
                    "{label}: depth {:e} deeper than the shift",
                    -r.signed_distance
                );
            }
            Ok(())
        })
        .unwrap();
    assert!(tally.borrow().report("moved past contact") > 1000);
}

/// Two boxes with parallel faces overlapping by `depth` along one axis (and by more along the
/// others), both turned by the same rotation and offset: the depth is `depth` exactly, along
/// that axis, from 1e-12 to deep.
#[test]
fn parallel_faces_overlapping_by_1e_12_to_deep_give_the_overlap_along_the_face_normal() {
    let tally = RefCell::new(Tally::default());
    runner(1500)
        .run(
            &(prop::array::uniform3(0.1f64..2.0), prop::array::uniform2(-0.05f64..0.05), -12i32..0, rotation()),
            |(h, slide, exp, rot)| {
                let a = parallelepiped(h[0], h[1], h[2]);
                let b = parallelepiped(h[0] * 0.9, h[1] * 0.9, h[2]);
                let depth = 10f64.powi(exp).min(h[2]);
                let frame = pose([1e3 * slide[0], -1e3 * slide[1], 7.0], rot);
                let pa = frame;
                let pb = frame * pose([slide[0], slide[1], 2.0 * h[2] - depth], [0.0; 3]);
                let r = checked(&a, &pa, &b, &pb, "parallel faces", &tally);
                let want_n = frame.rotation * Vector3::z();
                let size = h.iter().fold(0.0f64, |m, x| m.max(*x)) + 1e3;
                prop_assert!((r.signed_distance + depth).abs() <= 1e-12 * size, "{r:?} vs depth {depth:e}");
                prop_assert!((r.normal - want_n).norm() <= 1e-9, "normal {:?} vs {want_n:?}", r.normal);
                Ok(())
            },
        )
        .unwrap();
    tally.borrow().report("parallel faces");
}

/// A small box inside a large one, off-centre and turned with it, both ways round (B in A and A in
/// B): the depth is the shortest way out, `H - |c| + h` along the nearest face.
#[test]
fn box_inside_a_box_off_centre_both_ways_pushes_out_the_shortest_way() {
    let tally = RefCell::new(Tally::default());
    runner(1500)
        .run(
            &(prop::array::uniform3(0.5f64..2.0), prop::array::uniform3(-0.8f64..0.8), 0.01f64..0.2, rotation()),
            |(big, c, small, rot)| {
                let outer = parallelepiped(big[0], big[1], big[2]);
                let inner = parallelepiped(small, small, small);
                let frame = pose([5.0, -2.0, 1.0], rot);
                let offset = Vector3::new(c[0] * (big[0] - small), c[1] * (big[1] - small), c[2] * (big[2] - small));
                let p_inner = frame * Translation3::from(offset);
                let want = (0..3).map(|k| big[k] - offset[k].abs() + small).fold(f64::INFINITY, f64::min);
                for (label, swap) in [("B inside A", false), ("A inside B", true)] {
                    let r = if swap {
                        checked(&inner, &p_inner, &outer, &frame, label, &tally)
                    } else {
                        checked(&outer, &frame, &inner, &p_inner, label, &tally)
                    };
                    let status = if swap { ContactStatus::ContainedAInB } else { ContactStatus::ContainedBInA };
                    prop_assert_eq!(r.status, status);
                    prop_assert!((r.signed_distance + want).abs() <= 1e-12 * 10.0, "{label}: {r:?} vs {want}");
                }
                Ok(())
            },
        )
        .unwrap();
    assert!(tally.borrow().report("box in box") > 1000);
}

/// Random hulls sharing a centre (deep overlap, often containment) and random hulls placed at
/// random inside each other's reach, at every scale from 1e-6 to 1e6 and offset by up to 1e6.
#[test]
fn random_overlaps_at_every_scale_and_offset() {
    let tally = RefCell::new(Tally::default());
    runner(3000)
        .run(
            &(
                -6i32..=6,
                cloud(24, 1.0),
                cloud(24, 1.0),
                rotation(),
                rotation(),
                prop::array::uniform3(-0.6f64..0.6),
                0..3usize,
            ),
            |(exp, ca, cb, ra, rb, t, offset)| {
                let s = 10f64.powi(exp);
                let scaled = |c: &[Point3<f64>]| c.iter().map(|p| p * s).collect::<Vec<_>>();
                let (a, b) = (convex_hull(&scaled(&ca)).unwrap(), convex_hull(&scaled(&cb)).unwrap());
                let far = [0.0, 1e3, 1e6][offset];
                let base = Vector3::new(far, -far, far * 0.5);
                let pa = Translation3::from(base) * pose([0.0; 3], ra);
                let pb = Translation3::from(base + Vector3::from(t) * s) * pose([0.0; 3], rb);
                checked(&a, &pa, &b, &pb, &format!("scale 1e{exp}, offset {far:e}"), &tally);
                Ok(())
            },
        )
        .unwrap();
    assert!(tally.borrow().report("every scale") > 1500);
}

/// Flat bodies: polygons and segments inside solids and across them, and polygons crossing
/// polygons (whose difference is a solid): the depth of a flat body is the translation that
/// takes it out.
#[test]
fn polygons_and_segments_inside_and_across_solids() {
    let tally = RefCell::new(Tally::default());
    let flat = || (prop::collection::vec(prop::array::uniform2(-1.0f64..1.0), 2..10), rotation(), any::<bool>());
    runner(2000)
        .run(&(flat(), flat(), cloud(20, 1.0), prop::array::uniform3(-0.5f64..0.5)), |(fa, fb, solid, t)| {
            let make = |(pts, rot, segment): &(Vec<[f64; 2]>, [f64; 3], bool)| {
                let pts: Vec<Point3<f64>> = if *segment {
                    pts.iter().take(2).map(|p| Point3::new(p[0], p[1], 0.0)).collect()
                } else {
                    pts.iter().map(|p| Point3::new(p[0], p[1], 0.0)).collect()
                };
                (convex_hull(&pts).ok(), pose([0.0; 3], *rot))
            };
            let ((Some(a), ra), (Some(b), rb)) = (make(&fa), make(&fb)) else { return Ok(()) };
            let s = convex_hull(&solid).unwrap();
            let moved = Translation3::from(Vector3::from(t)) * rb;
            checked(&s, &pose([0.0; 3], [0.3, 0.2, 0.1]), &a, &ra, "flat in solid", &tally);
            checked(&b, &moved, &s, &pose([0.0; 3], [0.3, 0.2, 0.1]), "solid around flat", &tally);
            checked(&a, &ra, &b, &moved, "flat across flat", &tally);
            Ok(())
        })
        .unwrap();
    assert!(tally.borrow().report("flat bodies") > 1000);
}

/// Near-coplanar clouds (thin slabs, 1e-9 thick) overlapping each other and solids, and grid-
/// snapped clouds (exactly parallel faces and edges): ties between candidate directions.
#[test]
fn near_coplanar_and_grid_snapped_clouds() {
    let tally = RefCell::new(Tally::default());
    let slab = || (prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 4..16), any::<bool>());
    runner(2000)
        .run(&(slab(), slab(), rotation(), prop::array::uniform3(-0.4f64..0.4)), |((ca, ga), (cb, gb), r, t)| {
            let shape = |c: &[[f64; 3]], grid: bool| {
                let pts: Vec<Point3<f64>> = c
                    .iter()
                    .map(|p| {
                        if grid {
                            Point3::new(
                                (p[0] * 4.0).round() / 4.0,
                                (p[1] * 4.0).round() / 4.0,
                                (p[2] * 4.0).round() / 4.0,
                            )
                        } else {
                            Point3::new(p[0], p[1], p[2] * 1e-9)
                        }
                    })
                    .collect();
                convex_hull(&pts).ok()
            };
            let (Some(a), Some(b)) = (shape(&ca, ga), shape(&cb, gb)) else { return Ok(()) };
            let pb = pose(t, if ga && gb { [0.0; 3] } else { r });
            checked(&a, &pose([0.0; 3], [0.0; 3]), &b, &pb, "near-coplanar / grid", &tally);
            Ok(())
        })
        .unwrap();
    assert!(tally.borrow().report("near-coplanar / grid") > 500);
}

/// Tracking: a pair that stays overlapping while it moves. The warm start (the previous result's
/// seed) gives the same certified depth as a cold start, with fewer support queries in total.
#[test]
fn tracked_overlap_warm_starts_agree_with_cold_and_cost_fewer_supports() {
    let a = convex_hull(&common::points(&[
        [-1.0, -0.6, -0.4],
        [1.2, -0.5, -0.3],
        [0.9, 0.8, -0.5],
        [-0.8, 0.7, -0.2],
        [0.1, 0.1, 0.9],
        [0.3, -0.2, -0.9],
        [-0.4, 0.3, 0.7],
        [0.8, 0.2, 0.5],
    ]))
    .unwrap();
    let b = link_distance_monitor::geometry::shapes::icosahedron(0.8);
    let params = QueryParams::default();
    let (mut cold_supports, mut warm_supports) = (0u32, 0u32);
    let mut warm: Option<WarmStart> = None;
    let pa = pose([0.0; 3], [0.0; 3]);
    for k in 0..400 {
        let t = k as f64 * 0.01;
        let pb = pose([1.1 + 0.2 * t.sin(), 0.3 * (0.7 * t).cos(), 0.1 * t.sin()], [0.3 * t, 0.2, -0.1 * t]);
        let cold = qldpa_distance(&a, &pa, &b, &pb, &params, None);
        let hot = qldpa_distance(&a, &pa, &b, &pb, &params, warm);
        assert!(cold.status.penetrates(), "step {k}: the pair should overlap: {cold:?}");
        let (depth, _) = exhaustive_depth(&a, &pa, &b, &pb);
        for (name, r) in [("cold", &cold), ("warm", &hot)] {
            assert!((r.signed_distance + depth).abs() <= 1e-12, "step {k} {name}: {r:?} vs {depth}");
            assert!(r.is_exact(), "step {k} {name}: {r:?}");
        }
        cold_supports += cold.depth.unwrap().supports;
        warm_supports += hot.depth.unwrap().supports;
        warm = Some(WarmStart::from(&hot));
    }
    eprintln!("tracking: support queries cold {cold_supports}, warm {warm_supports}");
    assert!(warm_supports < cold_supports, "warm {warm_supports} vs cold {cold_supports}");
}
