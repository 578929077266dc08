//! Fixed families where distance methods usually fail: touching, parallel faces at tiny gaps,
//! edge–edge parallel contact, containment both ways, slight overlap, large offsets, tiny bodies,
//! flat and needle bodies, nearly coplanar clouds, duplicate points. Each checked against the
//! oracle, the certificate and, where it exists, the analytic answer.

mod common;

use common::{check_pair, pose};
use link_distance_monitor::geometry::shapes::{e_polyhedron, icosahedron, parallelepiped, tetrahedron};
use link_distance_monitor::geometry::{convex_hull, BodyKind, ContactStatus, ConvexPolyhedron};
use nalgebra::{Isometry3, Point3};

fn cube(h: f64) -> ConvexPolyhedron {
    parallelepiped(h, h, h)
}

fn hull(raw: &[[f64; 3]]) -> ConvexPolyhedron {
    convex_hull(&common::points(raw)).expect("hull")
}

const ROTATIONS: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [0.3, -0.2, 0.9], [1.1, 0.4, -0.7], [-2.0, 1.5, 0.25]];

/// Places a pair rigidly (same motion applied to both), so the analytic distance is unchanged.
fn moved(m: &Isometry3<f64>, p: &Isometry3<f64>) -> Isometry3<f64> {
    m * p
}

#[test]
fn parallel_faces_at_tiny_gaps() {
    let a = cube(0.5);
    let b = cube(0.3);
    for gap in [1.0, 1e-1, 1e-3, 1e-6, 1e-9, 1e-12] {
        for (k, rot) in ROTATIONS.iter().enumerate() {
            let m = pose([0.2, -0.4, 0.7], *rot);
            let pa = moved(&m, &Isometry3::identity());
            let pb = moved(&m, &pose([0.1, 0.05, 0.5 + 0.3 + gap], [0.0, 0.0, 0.0]));
            let c = check_pair(&a, &pa, &b, &pb, 1e-13, &format!("parallel gap {gap} rot {k}"));
            assert_eq!(c.qldpa.status, if gap >= 1e-12 { ContactStatus::Separated } else { ContactStatus::Touching });
            assert!((c.qldpa.distance - gap).abs() <= 1e-15 * 8.0, "gap {gap}: {}", c.qldpa.distance);
        }
    }
}

#[test]
fn touching_face_face_edge_edge_vertex_face() {
    let a = cube(0.5);
    // Face on face.
    let c = check_pair(&a, &Isometry3::identity(), &a, &pose([0.3, 0.2, 1.0], [0.0, 0.0, 0.0]), 1e-13, "face-face");
    assert_eq!(c.qldpa.status, ContactStatus::Touching);
    assert!(c.qldpa.distance <= 1e-15);
    assert!((c.qldpa.normal.z - 1.0).abs() < 1e-12, "normal {:?}", c.qldpa.normal);
    // Edge on edge, crossed at 90 degrees: cubes rotated 45 degrees about x and about y.
    let s = 0.5 * std::f64::consts::SQRT_2;
    let pa = pose([0.0, 0.0, 0.0], [std::f64::consts::FRAC_PI_4, 0.0, 0.0]);
    let pb = pose([0.0, 0.0, 2.0 * s], [0.0, std::f64::consts::FRAC_PI_4, 0.0]);
    let c = check_pair(&a, &pa, &a, &pb, 1e-13, "edge-edge crossed");
    assert_eq!(c.qldpa.status, ContactStatus::Touching);
    // Edge on edge, parallel (both rotated about x): contact along a segment.
    let pb = pose([0.3, 0.0, 2.0 * s], [std::f64::consts::FRAC_PI_4, 0.0, 0.0]);
    let c = check_pair(&a, &pa, &a, &pb, 1e-13, "edge-edge parallel");
    assert_eq!(c.qldpa.status, ContactStatus::Touching);
    // Parallel edges at small gaps.
    for gap in [1e-3, 1e-6, 1e-9] {
        let pb = pose([0.3, 0.0, 2.0 * s + gap], [std::f64::consts::FRAC_PI_4, 0.0, 0.0]);
        let c = check_pair(&a, &pa, &a, &pb, 1e-13, &format!("edge-edge parallel gap {gap}"));
        assert!((c.qldpa.distance - gap).abs() < 1e-14, "{} vs {gap}", c.qldpa.distance);
    }
    // Vertex on face: tetrahedron vertex (1,1,1)*s pointing down onto the cube's top face.
    let t = tetrahedron(0.2);
    let v = Point3::new(0.2, 0.2, 0.2);
    let rot = nalgebra::UnitQuaternion::rotation_between(&v.coords, &-nalgebra::Vector3::z()).unwrap();
    let pt = Isometry3::from_parts(nalgebra::Translation3::new(0.1, 0.0, 0.5 + v.coords.norm()), rot);
    let c = check_pair(&a, &Isometry3::identity(), &t, &pt, 1e-13, "vertex-face");
    assert_eq!(c.qldpa.status, ContactStatus::Touching);
}

#[test]
fn containment_both_ways_and_slight_overlap() {
    let big = icosahedron(1.0);
    let small = cube(0.1);
    let c = check_pair(&big, &Isometry3::identity(), &small, &pose([0.1, 0.2, -0.1], [0.4, 0.1, 0.2]), 1e-13, "B in A");
    assert_eq!(c.qldpa.status, ContactStatus::ContainedBInA);
    assert_eq!(c.qldpa.distance, 0.0);
    let c = check_pair(&small, &pose([0.1, 0.2, -0.1], [0.4, 0.1, 0.2]), &big, &Isometry3::identity(), 1e-13, "A in B");
    assert_eq!(c.qldpa.status, ContactStatus::ContainedAInB);
    // Concentric identical bodies: contained both ways; either verdict is a containment.
    let c = check_pair(&small, &Isometry3::identity(), &small, &Isometry3::identity(), 1e-13, "identical");
    assert_eq!(c.qldpa.distance, 0.0);
    // Slight overlaps.
    let a = cube(0.5);
    for depth in [1e-3, 1e-6, 1e-9] {
        for (k, rot) in ROTATIONS.iter().enumerate() {
            let m = pose([0.0, 0.0, 0.0], *rot);
            let pb = m * pose([0.2, 0.1, 1.0 - depth], [0.0, 0.0, 0.0]);
            let c = check_pair(&a, &m, &a, &pb, 1e-13, &format!("overlap {depth} rot {k}"));
            assert_eq!(c.qldpa.status, ContactStatus::Overlapping, "depth {depth}");
            assert_eq!(c.qldpa.distance, 0.0);
        }
    }
    // Internal touching: a small cube inside, sharing part of a face with the big one.
    let c = check_pair(
        &a,
        &Isometry3::identity(),
        &small,
        &pose([0.0, 0.0, 0.4], [0.0, 0.0, 0.0]),
        1e-13,
        "inner touching",
    );
    assert_eq!(c.qldpa.status, ContactStatus::ContainedBInA);
}

#[test]
fn large_offsets_and_tiny_bodies() {
    let a = icosahedron(0.3);
    let b = e_polyhedron(13, 10, 0.5, 0.5);
    for offset in [1e3, 1e6] {
        for gap in [0.5, 1e-3] {
            let base = pose([offset, -offset, offset], [0.0, 0.0, 0.0]);
            let pb = base * pose([0.0, 0.0, 0.3 * 1.902_113 + gap], [0.0, 0.0, 0.0]);
            check_pair(&a, &base, &b, &pb, 1e-12, &format!("offset {offset} gap {gap}"));
        }
    }
    // Vertices themselves far from their frame's origin.
    let far: Vec<[f64; 3]> =
        (0..8).map(|i| [1e6 + (i & 1) as f64, 1e6 + ((i >> 1) & 1) as f64, (i >> 2) as f64]).collect();
    let fa = hull(&far);
    check_pair(
        &fa,
        &Isometry3::identity(),
        &fa,
        &pose([0.0, 0.0, 1.0 + 1e-6], [0.0, 0.0, 0.0]),
        1e-12,
        "vertices at 1e6",
    );
    // Bodies of size 1e-4 at gaps of 1e-6 .. 1e-12.
    let t = tetrahedron(1e-4);
    let c4 = cube(1e-4);
    for gap in [1e-6, 1e-9, 1e-12] {
        let c = check_pair(
            &c4,
            &Isometry3::identity(),
            &c4,
            &pose([3e-5, 0.0, 2e-4 + gap], [0.0, 0.0, 0.0]),
            1e-12,
            &format!("tiny gap {gap}"),
        );
        assert_eq!(c.qldpa.status, ContactStatus::Separated, "tiny bodies {gap} apart");
        assert!((c.qldpa.distance - gap).abs() < 1e-18, "{} vs {gap}", c.qldpa.distance);
        for (k, rot) in ROTATIONS.iter().enumerate() {
            check_pair(
                &t,
                &pose([0.0, 0.0, 0.0], *rot),
                &c4,
                &pose([1e-4, 2e-4, 3e-4 + gap], [0.1, 0.2, 0.3]),
                1e-12,
                &format!("tiny {gap} {k}"),
            );
        }
    }
}

#[test]
fn flat_and_needle_bodies() {
    let square = hull(&[[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [0.2, 0.1, 0.0]]);
    assert_eq!(square.kind(), BodyKind::Polygon);
    let needle = hull(&[[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.3]]);
    assert_eq!(needle.kind(), BodyKind::Segment);
    let point = hull(&[[0.1, 0.2, 0.3], [0.1, 0.2, 0.3]]);
    assert_eq!(point.kind(), BodyKind::Point);
    let box_ = cube(0.5);
    let bodies = [&square, &needle, &point, &box_];
    let mut n = 0;
    for (i, a) in bodies.iter().enumerate() {
        for (j, b) in bodies.iter().enumerate() {
            for (k, rot) in ROTATIONS.iter().enumerate() {
                for dz in [0.0, 0.4, 1.0, 1.5, 2.0 + 1e-9, 3.0] {
                    let pb = pose([0.3, -0.2, dz], *rot);
                    check_pair(
                        a,
                        &Isometry3::identity(),
                        b,
                        &pb,
                        1e-12,
                        &format!("degenerate {i}-{j} rot {k} dz {dz}"),
                    );
                    n += 1;
                }
            }
        }
    }
    assert_eq!(n, 4 * 4 * 4 * 6);
    // Coplanar flat bodies side by side and overlapping.
    let c = check_pair(
        &square,
        &Isometry3::identity(),
        &square,
        &pose([2.5, 0.0, 0.0], [0.0, 0.0, 0.3]),
        1e-12,
        "coplanar apart",
    );
    assert_eq!(c.qldpa.status, ContactStatus::Separated);
    check_pair(
        &square,
        &Isometry3::identity(),
        &square,
        &pose([0.5, 0.0, 0.0], [0.0, 0.0, 0.3]),
        1e-12,
        "coplanar overlapping",
    );
    // A needle through a box, and a needle parallel to a face at 1e-9.
    let c = check_pair(&box_, &Isometry3::identity(), &needle, &Isometry3::identity(), 1e-12, "needle through box");
    assert_eq!(c.qldpa.distance, 0.0);
    let c = check_pair(
        &box_,
        &Isometry3::identity(),
        &needle,
        &pose([0.5 + 1e-9, 0.0, 0.0], [0.0, 0.0, 0.0]),
        1e-12,
        "needle along face",
    );
    assert!((c.qldpa.distance - 1e-9).abs() < 1e-15);
}

#[test]
fn nearly_coplanar_clouds_and_duplicates() {
    // A disc of points with 1e-9 relative out-of-plane noise: a thin solid, not a flat body.
    let mut pts = Vec::new();
    for i in 0..40 {
        let th = i as f64 * 0.157;
        let z = if i % 3 == 0 {
            1e-9
        } else if i % 3 == 1 {
            -1e-9
        } else {
            0.0
        };
        pts.push([th.cos(), th.sin(), z]);
    }
    let thin = hull(&pts);
    assert_eq!(thin.kind(), BodyKind::Solid, "1e-9 noise must give a thin solid");
    // Duplicates of every point change nothing.
    let mut dup = pts.clone();
    dup.extend(pts.iter().copied());
    let thin2 = hull(&dup);
    assert_eq!(thin2.num_vertices(), thin.num_vertices());
    let box_ = cube(0.5);
    for (k, rot) in ROTATIONS.iter().enumerate() {
        for dz in [0.5 + 1e-9, 0.52, 0.3, 2.0] {
            check_pair(
                &thin,
                &pose([0.0, 0.0, 0.0], *rot),
                &box_,
                &pose([0.1, 0.0, dz], [0.0, 0.0, 0.0]),
                1e-12,
                &format!("thin {k} {dz}"),
            );
        }
    }
    // Thin against thin, parallel at a gap of 1e-9.
    let c = check_pair(
        &thin,
        &Isometry3::identity(),
        &thin,
        &pose([0.2, 0.0, 2e-9 + 1e-9], [0.0, 0.0, 0.0]),
        1e-12,
        "thin-thin",
    );
    assert!((c.qldpa.distance - 1e-9).abs() < 1e-15, "{}", c.qldpa.distance);
}

/// Replays a contact-family fixture (`tests/fixtures/<name>.json`): for each case, B is brought
/// into contact along the oracle's normal, 1e-9 past it and 1e-9 short of it, and every QLDPA
/// variant is checked against the oracle and the certificate. Returns the oracle statuses seen.
fn replay_contact_fixture(name: &str) -> Vec<ContactStatus> {
    use link_distance_monitor::geometry::exhaustive_distance;
    use nalgebra::Translation3;
    let path = format!("{}/tests/fixtures/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let fx: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}")))
            .expect("fixture JSON");
    let cases = fx["cases"].as_array().expect("fixture has cases");
    assert!(!cases.is_empty());
    let mut seen = Vec::new();
    for (n, case) in cases.iter().enumerate() {
        let cloud = |k: &str| -> Vec<[f64; 3]> { serde_json::from_value(case[k].clone()).expect("cloud") };
        let placed = |k: &str| -> Isometry3<f64> {
            let t: [f64; 3] = serde_json::from_value(case[k]["translation"].clone()).expect("translation");
            let r: [f64; 3] = serde_json::from_value(case[k]["scaled_axis"].clone()).expect("scaled_axis");
            pose(t, r)
        };
        let (a, b) = (hull(&cloud("cloud_a")), hull(&cloud("cloud_b")));
        let (pa, pb) = (placed("pose_a"), placed("pose_b"));
        let o = exhaustive_distance(&a, &pa, &b, &pb);
        assert_eq!(o.status, ContactStatus::Separated, "{name} case {n}");
        for (k, shift) in [o.distance, o.distance + 1e-9, o.distance - 1e-9].into_iter().enumerate() {
            let moved_b = Translation3::from(-o.normal * shift) * pb;
            let c = check_pair(&a, &pa, &b, &moved_b, 1e-12, &format!("{name} case {n} shift {k}"));
            seen.push(c.oracle.status);
        }
    }
    seen
}

/// A flat triangle moved 1e-9 past contact: overlapping by 3e-13 only, so touching to rounding
/// (QLDPA said overlapping). See the fixture's `what`.
#[test]
fn bug_flat_triangle_past_contact_overlap_vs_touching() {
    let seen = replay_contact_fixture("bug_flat_triangle_past_contact_overlap_vs_touching");
    assert_eq!(seen[1], ContactStatus::Touching, "the first case is touching 1e-9 past contact");
}

/// Two edge pairs equally near to rounding at a 1e-10 gap: the farther pair's normal was returned
/// unchecked and failed the certificate.
#[test]
fn bug_near_tie_edge_pairs_wrong_normal() {
    let seen = replay_contact_fixture("bug_near_tie_edge_pairs_wrong_normal");
    assert!(
        seen.iter().skip(1).step_by(3).all(|s| *s == ContactStatus::Separated),
        "1e-9 past contact these pairs slide apart: {seen:?}"
    );
}

/// A near-tie witness pair 1.3e-13 farther than the nearest: the proven normal and b - a disagreed.
#[test]
fn bug_near_tie_witness_pair_off_normal() {
    let seen = replay_contact_fixture("bug_near_tie_witness_pair_off_normal");
    assert_eq!(seen[1], ContactStatus::Separated);
}

/// A needle-thin triangle crossing a flat one edge to edge at exact contact: the touching search
/// gave up after the first radius (QLDPA said overlapping).
#[test]
fn bug_edge_crossing_touch_search_gave_up() {
    let seen = replay_contact_fixture("bug_edge_crossing_touch_search_gave_up");
    assert_eq!(seen[0], ContactStatus::Touching);
}

/// A needle-thin solid and a flat quad 1e-9 past contact: a pair 1.6 times farther than the
/// nearest was returned as the global minimum.
#[test]
fn bug_sliver_faces_farther_pair_taken_as_minimum() {
    let seen = replay_contact_fixture("bug_sliver_faces_farther_pair_taken_as_minimum");
    assert_eq!(seen[1], ContactStatus::Separated);
}

/// Before: at large scale the swap algorithm's absolute step threshold (1e-10 here) was below
/// rounding, so it ran on, and iterates that had met to rounding were reported touching with a
/// zero normal: here two overlapping tetrahedra of size ~1e6 m (the case
/// `random_pairs_at_every_scale` shrank to) came out touching after 117 iterations.
#[test]
fn bug_swap_overlap_at_large_scale_reported_touching_without_normal() {
    use link_distance_monitor::geometry::{swap_distance, QueryParams};
    let ca = [
        [0.11747144828065391, -0.15927749835888833, -1.1192938618925794],
        [-1.7020769522133838, -0.10150165789941992, -0.5970344617602543],
        [0.3970329541976513, -0.02337475594912611, -1.028632880475791],
        [1.456530933829593, 0.0, 0.0],
    ];
    let cb = [
        [0.09317016946266388, -1.2192467758005114, 0.12454621001705385],
        [0.13102799127309675, 0.6013730752524282, 0.29400554102406695],
        [0.09971378976767642, -0.3582499891414619, -0.1719998647894067],
        [0.0, 0.0, 0.0],
    ];
    let (ta, ra) = (
        [-0.41617136255057735, -0.8670518225798535, 1.0114622419094055],
        [2.3193155768234366, 1.8507591375282828, -0.25343841651752214],
    );
    let (tb, rb) = (
        [-0.20707907210682894, -1.1362324067551046, 2.0272624169481666],
        [1.171651583709015, 2.595827328007116, -0.4292950164814473],
    );
    let (unit, c) = (10f64.powf(5.64300314470059), [0.0, -4.232075545949262, -6.681384239577063]);
    let scaled = |cl: &[[f64; 3]]| hull(&cl.iter().map(|p| p.map(|x| x * unit)).collect::<Vec<_>>());
    let (a, b) = (scaled(&ca), scaled(&cb));
    let at = |t: [f64; 3]| [(t[0] + c[0]) * unit, (t[1] + c[1]) * unit, (t[2] + c[2]) * unit];
    let (pa, pb) = (pose(at(ta), ra), pose(at(tb), rb));
    let checked = check_pair(&a, &pa, &b, &pb, 1e-12, "tetrahedra at 1e6 m");
    assert_eq!(checked.oracle.status, ContactStatus::Overlapping);
    let r = swap_distance(&a, &pa, &b, &pb, &QueryParams { eps: 1e-10, ..QueryParams::default() });
    assert_eq!(r.status, ContactStatus::Overlapping, "swap result: {r:?}");
    assert_eq!(r.distance, 0.0, "{r:?}");
    assert!(r.stats.swap_iterations < QueryParams::default().max_swap_iterations, "ran to the iteration limit: {r:?}");
}

/// A vertex of A 5.4e-13 from a face of B (a separated pair moved 1e-12 past contact, found by
/// `penetration_vs_oracle`): the witness features came out vertex-vertex, the true normal (B's face
/// normal) lay 0.12 rad from the rounded witness direction, beyond the 0.1 the normal search looked
/// at, and the certificate refuted the normal (its slab proved -0.157).
#[test]
fn bug_vertex_face_gap_5e_13_normal_search_too_narrow_certificate_failed() {
    let a = hull(&[
        [-0.20870455215139652, -0.28820675878775187, 0.9985330732160278],
        [-0.023596147945781853, -0.3724121260609975, 1.1627685800836562],
        [0.0, 0.0, 0.0],
        [-0.24213717464623571, 0.0, 0.0],
    ]);
    let b = hull(&[
        [-1.6542521589230286, 0.0, 0.7506509456274435],
        [0.0, -0.035600572194441786, -0.532261114533521],
        [0.0, -0.04540493288626005, 0.14728590705996225],
        [0.0, 0.0, 0.6979439889265676],
        [-1.953938686044263, -0.02714862304108978, -0.4948919370362725],
    ]);
    let pa = pose([0.0; 3], [-2.9508928951072098, -1.8434858782129318, -2.022584989902063]);
    let pb = pose([3.0, 0.5, -0.2], [-1.7891782717402707, -0.6439710164209262, 0.48620100852792814]);
    let o = link_distance_monitor::geometry::exhaustive_distance(&a, &pa, &b, &pb);
    assert_eq!(o.status, ContactStatus::Separated);
    for delta in [1e-9, 1e-12] {
        let moved = nalgebra::Translation3::from(-o.normal * (o.distance + delta)) * pb;
        let c = check_pair(&a, &pa, &b, &moved, 1e-12, &format!("{delta:e} past contact"));
        assert_eq!(c.qldpa.status, ContactStatus::Separated);
    }
}
