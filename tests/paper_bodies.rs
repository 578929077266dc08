//! The paper's bodies (Section 4): five relative positions per family as in Tables 1–2, and the
//! relative-position sequences of Tables 3–4 (distance 1 down to 1e-4), against the oracle and
//! analytic distances.

mod common;

use common::{check_pair, pose};
use link_distance_monitor::geometry::shapes::{e_polyhedron, icosahedron, ladder, parallelepiped, tetrahedron};
use link_distance_monitor::geometry::{qldpa_distance, ContactStatus, ConvexPolyhedron, Exit, QueryParams};
use nalgebra::Isometry3;

/// Five relative positions (translation + rotation of B), the last with a large rotation.
const POSITIONS: [([f64; 3], [f64; 3]); 5] = [
    ([3.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([0.5, 2.5, 0.3], [0.3, 0.2, 0.1]),
    ([-1.0, -0.7, 2.8], [1.2, -0.4, 0.8]),
    ([2.0, 2.0, 2.0], [-0.5, 2.0, 0.3]),
    ([0.1, -3.0, -0.5], [2.5, 1.0, -1.5]),
];

fn five_positions(a: &ConvexPolyhedron, b: &ConvexPolyhedron, label: &str) {
    for (k, (t, r)) in POSITIONS.iter().enumerate() {
        let c = check_pair(
            a,
            &pose([0.0, 0.0, 0.0], [0.1, 0.2, 0.3]),
            b,
            &pose(*t, *r),
            1e-12,
            &format!("{label} position {k}"),
        );
        assert_eq!(c.qldpa.status, ContactStatus::Separated, "{label} position {k}");
    }
}

#[test]
fn table1_small_bodies() {
    five_positions(&tetrahedron(0.5), &tetrahedron(0.5), "tetrahedra");
    five_positions(&parallelepiped(0.5, 0.3, 0.2), &parallelepiped(0.4, 0.4, 0.1), "parallelepipeds");
    five_positions(&icosahedron(0.5), &icosahedron(0.5), "icosahedra");
    for (m, n) in [(7, 4), (7, 10), (13, 10), (17, 10), (23, 10), (27, 10), (37, 10)] {
        let e = e_polyhedron(m, n, 0.5, 0.5);
        five_positions(&e, &e, &format!("E({m},{n})"));
        // One of the experiments deforms one body with c = 10.
        let deformed = e_polyhedron(m, n, 0.5, 10.0);
        let c = check_pair(
            &e,
            &Isometry3::identity(),
            &deformed,
            &pose([2.0, 0.5, -3.0], [0.4, 0.3, 0.0]),
            1e-12,
            &format!("E({m},{n}) deformed"),
        );
        assert_eq!(c.qldpa.status, ContactStatus::Separated);
    }
}

#[test]
fn table2_large_e_polyhedra() {
    // The exhaustive oracle is O(F^2): check the largest sizes against the analytic pole-to-pole
    // distance instead, and mid sizes against the oracle.
    for (m, n) in [(53, 10), (103, 10)] {
        let e = e_polyhedron(m, n, 0.5, 0.5);
        check_pair(
            &e,
            &Isometry3::identity(),
            &e,
            &pose([1.5, 0.2, 0.3], [0.2, 0.1, 0.4]),
            1e-12,
            &format!("E({m},{n})"),
        );
    }
    for (m, n) in [(503, 10), (1203, 10)] {
        let e = e_polyhedron(m, n, 0.5, 0.5);
        for gap in [1.0, 1e-2, 1e-4] {
            // B stacked on A along z: top pole of A at z = 1, bottom pole of B at z = 1 + gap.
            let r = qldpa_distance(
                &e,
                &Isometry3::identity(),
                &e,
                &pose([0.0, 0.0, 1.0 + gap], [0.0, 0.0, 0.0]),
                &QueryParams::default(),
                None,
            );
            assert_eq!(r.exit, Exit::GlobalMinimum);
            assert!((r.distance - gap).abs() < 1e-13, "E({m},{n}) gap {gap}: {}", r.distance);
            let cert = link_distance_monitor::geometry::certify(
                &e,
                &Isometry3::identity(),
                &e,
                &pose([0.0, 0.0, 1.0 + gap], [0.0, 0.0, 0.0]),
                &r,
            );
            assert!(cert.holds, "{cert:?}");
        }
    }
}

#[test]
fn relative_position_sequences_tables_3_and_4() {
    // Table 3 analogue: two ladders with parallel long faces (quasi-parallel nearest boundaries,
    // where SA converges slowly); Table 4 analogue: E-polyhedra side by side.
    let l = ladder(6.0, 1.0);
    let e = e_polyhedron(27, 10, 0.5, 0.5);
    let ladder_top = 0.6 * 0.5; // top face z of the heptagon (width 1)
    assert!(l.validate(1.0).is_ok());
    let ladder_bottom = -0.9 * 0.5; // bottom face z
    for d in [1.0, 0.5, 0.1, 0.01, 0.001, 0.0001] {
        let pb = pose([0.7, 0.0, ladder_top - ladder_bottom + d], [0.0, 0.0, 0.0]);
        let c = check_pair(&l, &Isometry3::identity(), &l, &pb, 1e-12, &format!("ladders at {d}"));
        assert!((c.qldpa.distance - d).abs() < 1e-14, "ladders at {d}: {}", c.qldpa.distance);
        let pe = pose([1.0 + d, 0.0, 0.0], [0.0, 0.0, 0.0]);
        let c = check_pair(&e, &Isometry3::identity(), &e, &pe, 1e-12, &format!("E side by side at {d}"));
        assert!((c.qldpa.distance - d).abs() < 1e-14, "E at {d}: {}", c.qldpa.distance);
    }
}
