//! The paper's test bodies (Section 4.1), built with exact face topology (no hull needed), and
//! rigid motions to place them.
//!
//! - tetrahedron (4 vertices, 4 faces), parallelepiped (8, 6), icosahedron (12, 20) with the
//!   paper's reference vertices `(0, ±t, ±1)`, `(±1, 0, ±t)`, `(±t, ±1, 0)`, `t = 1.618034`;
//! - E-polyhedra inscribed in `x²/a² + y²/b² + (z - c)²/c² = 1`, split axially into `m` levels
//!   (two poles and `m - 2` rings) and radially into `n` sectors: `(m - 2) n + 2` vertices and
//!   `(m - 1) n` faces (quadrilaterals between rings, triangles at the poles). The quads are planar
//!   when `a = b` (isosceles trapezoids); for `a != b` use the hull of [`e_polyhedron_points`];
//! - the "ladder" body of Tables 3–4: the paper lost its figure, leaving 14 vertices and 9 faces.
//!   The only convex polyhedra with V = 14 and F = 9 (so E = 21) that read as a ladder rail are
//!   prisms over a heptagon; we use a long prism over an irregular heptagon with flat top and bottom faces.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::polyhedron::{BodyKind, ConvexPolyhedron};

/// The paper's golden-ratio constant, to the digits it printed.
pub const PAPER_T: f64 = 1.618034;

fn build(vertices: Vec<Point3<f64>>, faces: Vec<Vec<u32>>) -> ConvexPolyhedron {
    ConvexPolyhedron::from_faces(BodyKind::Solid, vertices, &faces).expect("built-in test body has valid topology")
}

/// Regular-ish tetrahedron with vertices `(1,1,1), (1,-1,-1), (-1,1,-1), (-1,-1,1)` scaled by `s`.
pub fn tetrahedron(s: f64) -> ConvexPolyhedron {
    let v = vec![Point3::new(s, s, s), Point3::new(s, -s, -s), Point3::new(-s, s, -s), Point3::new(-s, -s, s)];
    build(v, vec![vec![0, 1, 2], vec![0, 3, 1], vec![0, 2, 3], vec![1, 3, 2]])
}

/// Faces of a box whose vertex `i` has its x, y, z at the high end where bits 0, 1, 2 of `i`
/// are set; counter-clockwise seen from outside.
pub(crate) const BOX_FACES: [[u32; 4]; 6] =
    [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];

/// Axis-aligned box with half-extents `(hx, hy, hz)` centred at the origin.
pub fn parallelepiped(hx: f64, hy: f64, hz: f64) -> ConvexPolyhedron {
    let v: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { -hx } else { hx },
                if i & 2 == 0 { -hy } else { hy },
                if i & 4 == 0 { -hz } else { hz },
            )
        })
        .collect();
    build(v, BOX_FACES.iter().map(|f| f.to_vec()).collect())
}

/// The paper's reference icosahedron, scaled by `s`.
pub fn icosahedron(s: f64) -> ConvexPolyhedron {
    let t = PAPER_T;
    let raw = [
        [0.0, t, 1.0],
        [0.0, -t, -1.0],
        [0.0, t, -1.0],
        [0.0, -t, 1.0],
        [1.0, 0.0, t],
        [-1.0, 0.0, t],
        [1.0, 0.0, -t],
        [-1.0, 0.0, -t],
        [t, 1.0, 0.0],
        [-t, -1.0, 0.0],
        [t, -1.0, 0.0],
        [-t, 1.0, 0.0],
    ];
    let v: Vec<Point3<f64>> = raw.iter().map(|p| Point3::new(p[0] * s, p[1] * s, p[2] * s)).collect();
    // Faces: every triple of mutually adjacent vertices (edge length 2 in the unscaled body),
    // oriented outwards.
    let mut faces = Vec::new();
    let adj = |i: usize, j: usize| ((v[i] - v[j]).norm() / s - 2.0).abs() < 1e-3;
    for i in 0..12 {
        for j in i + 1..12 {
            for k in j + 1..12 {
                if adj(i, j) && adj(j, k) && adj(i, k) {
                    let n = (v[j] - v[i]).cross(&(v[k] - v[i]));
                    if n.dot(&v[i].coords) > 0.0 {
                        faces.push(vec![i as u32, j as u32, k as u32]);
                    } else {
                        faces.push(vec![i as u32, k as u32, j as u32]);
                    }
                }
            }
        }
    }
    build(v, faces)
}

/// Vertices of the E-polyhedron `(m, n, a, b, c)`: pole `(0, 0, 0)`, rings at polar angles
/// `φ_i = π i / (m - 1)`, `i = 1..m-2`, pole `(0, 0, 2c)`. Requires `m >= 3`, `n >= 3`.
pub fn e_polyhedron_points(m: usize, n: usize, a: f64, b: f64, c: f64) -> Vec<Point3<f64>> {
    assert!(m >= 3 && n >= 3, "E-polyhedron needs m >= 3 and n >= 3");
    let mut v = Vec::with_capacity((m - 2) * n + 2);
    v.push(Point3::new(0.0, 0.0, 0.0));
    for i in 1..m - 1 {
        let phi = std::f64::consts::PI * i as f64 / (m - 1) as f64;
        let (sp, cp) = phi.sin_cos();
        for j in 0..n {
            let theta = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let (st, ct) = theta.sin_cos();
            v.push(Point3::new(a * sp * ct, b * sp * st, c * (1.0 - cp)));
        }
    }
    v.push(Point3::new(0.0, 0.0, 2.0 * c));
    v
}

/// The E-polyhedron with explicit faces (requires `a == b` so that the quads are planar).
pub fn e_polyhedron(m: usize, n: usize, a: f64, c: f64) -> ConvexPolyhedron {
    let v = e_polyhedron_points(m, n, a, a, c);
    let rings = m - 2;
    let ring = |i: usize, j: usize| (1 + i * n + (j % n)) as u32;
    let top = (v.len() - 1) as u32;
    let mut faces = Vec::with_capacity((m - 1) * n);
    // Bottom cap (pole at z = 0, outward normal roughly -z): seen from below, counter-clockwise
    // means decreasing theta.
    for j in 0..n {
        faces.push(vec![0, ring(0, j + 1), ring(0, j)]);
    }
    for i in 0..rings - 1 {
        for j in 0..n {
            faces.push(vec![ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    for j in 0..n {
        faces.push(vec![top, ring(rings - 1, j), ring(rings - 1, j + 1)]);
    }
    build(v, faces)
}

/// The 14-vertex, 9-face "ladder" body: a prism of length `length` along x over an irregular
/// heptagon of width about `width` (see the module docs for why this shape).
pub fn ladder(length: f64, width: f64) -> ConvexPolyhedron {
    // Irregular convex heptagon in the (y, z) plane, counter-clockwise seen from +x, with a flat
    // top (z = 0.6) and bottom (z = -0.9) so that stacked ladders have parallel nearest faces.
    let hept = [(-0.5, -0.9), (0.6, -0.9), (1.0, -0.3), (0.9, 0.6), (0.1, 0.6), (-0.7, 0.5), (-1.0, -0.2)];
    let mut v = Vec::with_capacity(14);
    for &x in &[-length / 2.0, length / 2.0] {
        for &(y, z) in &hept {
            v.push(Point3::new(x, y * width / 2.0, z * width / 2.0));
        }
    }
    let mut faces = Vec::new();
    faces.push((0..7u32).rev().collect::<Vec<_>>()); // x = -L/2, normal -x
    faces.push((7..14u32).collect::<Vec<_>>()); // x = +L/2, normal +x
    for j in 0..7u32 {
        let k = (j + 1) % 7;
        faces.push(vec![j, k, k + 7, j + 7]);
    }
    build(v, faces)
}

/// Rigid motion from a translation and a rotation given as axis-angle (radians).
pub fn rigid_motion(translation: Vector3<f64>, axis_angle: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(translation), UnitQuaternion::from_scaled_axis(axis_angle))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_bodies_have_the_paper_counts_and_valid_topology() {
        let t = tetrahedron(1.0);
        assert_eq!((t.num_vertices(), t.num_faces()), (4, 4));
        let p = parallelepiped(1.0, 2.0, 3.0);
        assert_eq!((p.num_vertices(), p.num_faces()), (8, 6));
        let i = icosahedron(1.0);
        assert_eq!((i.num_vertices(), i.num_faces()), (12, 20));
        let l = ladder(10.0, 1.0);
        assert_eq!((l.num_vertices(), l.num_faces()), (14, 9));
        for (m, n) in [(7, 4), (7, 10), (53, 10), (1203, 10)] {
            let e = e_polyhedron(m, n, 0.5, 0.5);
            assert_eq!(e.num_vertices(), (m - 2) * n + 2);
            assert_eq!(e.num_faces(), (m - 1) * n);
            e.validate(4.0).unwrap();
        }
        let deformed = e_polyhedron(13, 10, 0.5, 10.0);
        deformed.validate(4.0).unwrap();
        for body in [t, p, i, l] {
            body.validate(1.0).unwrap();
        }
        assert!((parallelepiped(1.0, 2.0, 3.0).volume() - 48.0).abs() < 1e-12);
    }
}
