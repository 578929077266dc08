//! Penetration depth: QLDPA (cold, and tracked: warm-started from the previous pose's result),
//! parry3d-f64 (`query::contact`: GJK, then EPA) and Coal (`coal.distance`: GJK, then EPA, through
//! its Python bindings) on overlapping pairs: Panda link hulls moved into overlap, random hulls, and
//! the families where EPA-style methods are known to fail.
//!
//! Every case has a reference signed distance: the exhaustive oracle (`exhaustive_distance` for
//! the status, `exhaustive_depth` for the depth, both brute force) where affordable, else a QLDPA
//! result that `certify` accepts (its candidate scan, independent of the inner polytope, when
//! `E_A · E_B` is within its budget; else the result's own inner-polytope lower bound).

use super::*;
use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::DepthExit;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `E_A · E_B` up to which `certify` checks a depth with its own candidate scan (the geometry's
/// `penetration::scan::SCAN_BUDGET`, not public).
const CERTIFY_SCAN_BUDGET: usize = 4_000_000;

/// `E_A · E_B · (V_A + V_B)` up to which the brute-force oracle is the reference (~0.3 s a case).
const ORACLE_BUDGET: usize = 400_000_000;

/// Relative error beyond which a depth (or a direction's support overlap) is wrong.
pub(crate) const WRONG: f64 = 1e-9;

/// Angle (rad) beyond which a normal is wrong when the optimal direction is unique.
pub(crate) const WRONG_ANGLE: f64 = 1e-6;

#[derive(Clone)]
pub(crate) struct PenCase {
    pub(crate) case: Case,
    /// B's pose one tracking step earlier (moved by 1e-3 of the size and turned by 1e-3 rad): the
    /// tracked (warm) query starts from the result there, as the node does between updates.
    pub(crate) prev_pb: Isometry3<f64>,
}

pub(crate) struct PenFamily {
    pub(crate) name: &'static str,
    /// Counted in the "robot links" group of the chart and the targets.
    pub(crate) robot: bool,
    pub(crate) cases: Vec<PenCase>,
}

/// Length scale of a placed pair: the larger body size, or the coordinates' magnitude when larger
/// (at 1e6 the coordinates themselves carry ~1e-10 of rounding).
pub(crate) fn pen_scale(c: &Case) -> f64 {
    c.scale().max(c.pa.translation.vector.amax()).max(c.pb.translation.vector.amax())
}

fn rot(rng: &mut ChaCha8Rng) -> [f64; 3] {
    [rng.random_range(-3.2..3.2), rng.random_range(-3.2..3.2), rng.random_range(-3.2..3.2)]
}

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let n = v.norm();
        if (0.1..=1.0).contains(&n) {
            return v / n;
        }
    }
}

/// Hull of `n` random points in a box of random half-extents (0.1..1) · `scale`.
fn cloud_hull(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> ConvexPolyhedron {
    let s = [rng.random_range(0.1..1.0), rng.random_range(0.1..1.0), rng.random_range(0.1..1.0)];
    let pts: Vec<Point3<f64>> = (0..n)
        .map(|_| {
            Point3::new(
                rng.random_range(-1.0..1.0) * s[0] * scale,
                rng.random_range(-1.0..1.0) * s[1] * scale,
                rng.random_range(-1.0..1.0) * s[2] * scale,
            )
        })
        .collect();
    convex_hull(&pts).expect("random cloud hull")
}

/// Hull of `n` points spread evenly (Fibonacci) over an ellipsoid of semi-axes `axes`: every point
/// is a vertex (a dense hull).
pub(crate) fn dense_hull(n: usize, axes: [f64; 3]) -> ConvexPolyhedron {
    let pts: Vec<Point3<f64>> = (0..n)
        .map(|i| {
            let (t, s) = (i as f64 * 2.399963229728653, (i as f64 + 0.5) / n as f64);
            let z = 1.0 - 2.0 * s;
            let r = (1.0 - z * z).sqrt();
            Point3::new(axes[0] * r * t.cos(), axes[1] * r * t.sin(), axes[2] * z)
        })
        .collect();
    convex_hull(&pts).expect("dense hull")
}

/// B's pose one tracking step before `pb`: moved by 1e-3 · `size` and turned by 1e-3 rad about its
/// own origin.
fn previous(rng: &mut ChaCha8Rng, pb: &Isometry3<f64>, size: f64) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_scaled_axis(unit(rng) * 1e-3);
    Translation3::from(unit(rng) * 1e-3 * size) * pb * turn
}

/// `pb` moved along the separating normal by the distance plus `delta` (past contact by `delta`
/// when positive), or `None` when the pair does not start separated.
fn moved_past_contact(
    a: &ConvexPolyhedron,
    pa: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: &Isometry3<f64>,
    delta: f64,
) -> Option<Isometry3<f64>> {
    let r = qldpa_distance(a, pa, b, pb, &QueryParams::default(), None);
    (r.status == ContactStatus::Separated).then(|| Translation3::from(-r.normal * (r.distance + delta)) * pb)
}

fn push(
    v: &mut Vec<PenCase>,
    rng: &mut ChaCha8Rng,
    id: String,
    a: &ConvexPolyhedron,
    pa: Isometry3<f64>,
    b: &ConvexPolyhedron,
    pb: Isometry3<f64>,
) {
    let case = Case::new(id, a, pa, b, pb);
    let prev_pb = previous(rng, &pb, case.scale());
    v.push(PenCase { case, prev_pb });
}

/// Random placement of two robot hulls at a centre distance of 0.6–1.2 of their mean size (as in
/// the distance table).
fn robot_placement(
    rng: &mut ChaCha8Rng,
    hulls: &[(String, ConvexPolyhedron)],
) -> (String, ConvexPolyhedron, Isometry3<f64>, ConvexPolyhedron, Isometry3<f64>) {
    let i = rng.random_range(0..hulls.len());
    let j = rng.random_range(0..hulls.len());
    let (a, b) = (&hulls[i].1, &hulls[j].1);
    let t = unit(rng) * 0.5 * (a.size() + b.size()) * rng.random_range(0.6..1.2);
    let pa = pose([0.0; 3], rot(rng));
    let pb = pose([0.0; 3], rot(rng));
    let shift = t - ((pb * b.centroid()) - (pa * a.centroid()));
    (format!("{}-{}", hulls[i].0, hulls[j].0), a.clone(), pa, b.clone(), Translation3::from(shift) * pb)
}

/// The penetration families. `robots` are the Panda link hulls (none when the venv is missing).
pub(crate) fn penetration_families(quick: bool, robots: Option<&[(String, ConvexPolyhedron)]>) -> Vec<PenFamily> {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let n = if quick { 4 } else { 40 };
    let n_robot = if quick { 10 } else { 120 };
    let mut fams = Vec::new();
    let tiny_delta = |k: usize| 10f64.powi(-(3 + (k % 10) as i32));

    if let Some(hulls) = robots {
        let mut v = Vec::new();
        for k in 0..n_robot {
            let (name, a, pa, b, pb) = robot_placement(&mut rng, hulls);
            let size = a.size().max(b.size());
            let depth = size * 10f64.powf(rng.random_range(-3.0..-0.7));
            let pb = moved_past_contact(&a, &pa, &b, &pb, depth).unwrap_or(pb);
            push(&mut v, &mut rng, format!("pen-robot/{name}/{k}"), &a, pa, &b, pb);
        }
        fams.push(PenFamily { name: "robot link hulls (Panda), overlap 1e-3..0.2 L", robot: true, cases: v });
        let mut v = Vec::new();
        let mut k = 0;
        while v.len() < n_robot {
            let (name, a, pa, b, pb) = robot_placement(&mut rng, hulls);
            if let Some(pb) = moved_past_contact(&a, &pa, &b, &pb, tiny_delta(k)) {
                push(&mut v, &mut rng, format!("pen-robot-tiny/{name}/{k}"), &a, pa, &b, pb);
            }
            k += 1;
        }
        fams.push(PenFamily { name: "robot link hulls moved 1e-3..1e-12 past contact", robot: true, cases: v });
    }

    let mut v = Vec::new();
    for k in 0..n {
        let (a, b) = (cloud_hull(&mut rng, 20, 1.0), cloud_hull(&mut rng, 20, 1.0));
        let (pa, pb) =
            (pose([0.0; 3], rot(&mut rng)), pose((unit(&mut rng) * rng.random_range(0.0..1.0)).into(), rot(&mut rng)));
        let depth = a.size().max(b.size()) * 10f64.powf(rng.random_range(-3.0..-0.5));
        let pb = moved_past_contact(&a, &pa, &b, &pb, depth).unwrap_or(pb);
        push(&mut v, &mut rng, format!("pen-random/{k}"), &a, pa, &b, pb);
    }
    fams.push(PenFamily { name: "random hulls (20 points), overlapping", robot: false, cases: v });

    for (name, id, signed) in [
        ("random hulls moved 1e-3..1e-12 past contact", "pen-past", false),
        ("touching ±1e-9 (random hulls)", "pen-touch", true),
    ] {
        let mut v = Vec::new();
        let mut k = 0;
        while v.len() < n {
            let (a, b) = (cloud_hull(&mut rng, 20, 1.0), cloud_hull(&mut rng, 20, 1.0));
            let (pa, pb) = (pose([0.0; 3], rot(&mut rng)), pose((unit(&mut rng) * 3.0).into(), rot(&mut rng)));
            let delta = if signed {
                if k % 2 == 0 {
                    1e-9
                } else {
                    -1e-9
                }
            } else {
                tiny_delta(k)
            };
            if let Some(pb) = moved_past_contact(&a, &pa, &b, &pb, delta) {
                push(&mut v, &mut rng, format!("{id}/{k}"), &a, pa, &b, pb);
            }
            k += 1;
        }
        fams.push(PenFamily { name, robot: false, cases: v });
    }

    // Parallel faces: B's top and bottom faces parallel to A's, overlapping by `depth` along z.
    let mut v = Vec::new();
    for k in 0..n {
        let h = [rng.random_range(0.1..1.0), rng.random_range(0.1..1.0), rng.random_range(0.1..1.0)];
        let (a, b) = (parallelepiped(h[0], h[1], h[2]), parallelepiped(0.9 * h[0], 0.9 * h[1], h[2]));
        let depth = 10f64.powf(rng.random_range(-12.0..-1.0)).min(0.5 * h[2]);
        let frame = pose((unit(&mut rng) * 2.0).into(), rot(&mut rng));
        let slide = [rng.random_range(-0.05..0.05) * h[0], rng.random_range(-0.05..0.05) * h[1]];
        push(
            &mut v,
            &mut rng,
            format!("pen-parallel/{k}"),
            &a,
            frame,
            &b,
            frame * pose([slide[0], slide[1], 2.0 * h[2] - depth], [0.0; 3]),
        );
    }
    fams.push(PenFamily { name: "face-face parallel overlap, depth 1e-12..1e-1", robot: false, cases: v });

    // Edge-edge: A's top edge (a cube turned 45° about y) crosses B's bottom edge (turned 45° about
    // x, then twisted about z); the edges overlap by `depth` along z.
    let s2 = std::f64::consts::SQRT_2;
    let q = std::f64::consts::FRAC_PI_4;
    let mut v = Vec::new();
    for k in 0..n {
        let h = rng.random_range(0.1..1.0);
        let cube = parallelepiped(h, h, h);
        let depth = 10f64.powf(rng.random_range(-12.0..-1.0)) * h;
        let frame = pose((unit(&mut rng) * 2.0).into(), rot(&mut rng));
        let twist = UnitQuaternion::from_scaled_axis(Vector3::z() * rng.random_range(-0.6..0.6));
        let pa = frame * pose([0.0; 3], [0.0, q, 0.0]);
        let slide = [rng.random_range(-0.3..0.3) * h, rng.random_range(-0.3..0.3) * h];
        let pb = frame
            * Isometry3::from_parts(
                Translation3::new(slide[0], slide[1], 2.0 * s2 * h - depth),
                twist * UnitQuaternion::from_scaled_axis(Vector3::x() * q),
            );
        push(&mut v, &mut rng, format!("pen-edge/{k}"), &cube, pa, &cube, pb);
    }
    fams.push(PenFamily { name: "edge-edge, depth 1e-12..1e-1 of the size", robot: false, cases: v });

    // Vertex-face: B's vertex (a cube turned so that a diagonal is vertical) pokes `depth` into A's
    // top face.
    let diag = UnitQuaternion::rotation_between(&Vector3::new(-1.0, -1.0, -1.0), &(-Vector3::z())).unwrap();
    let mut v = Vec::new();
    for k in 0..n {
        let h = rng.random_range(0.1..1.0);
        let a = parallelepiped(h, h, h);
        let b = parallelepiped(0.5 * h, 0.5 * h, 0.5 * h);
        let depth = 10f64.powf(rng.random_range(-12.0..-1.0)) * h;
        let frame = pose((unit(&mut rng) * 2.0).into(), rot(&mut rng));
        let twist = UnitQuaternion::from_scaled_axis(Vector3::z() * rng.random_range(-3.0..3.0));
        let slide = [rng.random_range(-0.5..0.5) * h, rng.random_range(-0.5..0.5) * h];
        let pb = frame
            * Isometry3::from_parts(
                Translation3::new(slide[0], slide[1], h + 0.5 * h * 3f64.sqrt() - depth),
                twist * diag,
            );
        push(&mut v, &mut rng, format!("pen-vertex/{k}"), &a, frame, &b, pb);
    }
    fams.push(PenFamily { name: "vertex-face, depth 1e-12..1e-1 of the size", robot: false, cases: v });

    let mut v = Vec::new();
    for k in 0..n {
        let (a, b) = (cloud_hull(&mut rng, 20, 1.0), cloud_hull(&mut rng, 20, 1.0));
        let off = unit(&mut rng) * 0.05 * a.size().max(b.size());
        let pa = pose([0.0; 3], rot(&mut rng));
        let pb = pose([0.0; 3], rot(&mut rng));
        let shift = off - ((pb * b.centroid()) - (pa * a.centroid()));
        push(&mut v, &mut rng, format!("pen-deep/{k}"), &a, pa, &b, Translation3::from(shift) * pb);
    }
    fams.push(PenFamily { name: "deep overlap (centroids 0.05 L apart)", robot: false, cases: v });

    // One body inside the other, off-centre: a small random hull inside a box, both ways round.
    for (name, id, swap) in
        [("B inside A, off-centre", "pen-b-in-a", false), ("A inside B, off-centre", "pen-a-in-b", true)]
    {
        let mut v = Vec::new();
        for k in 0..n {
            let big = [rng.random_range(0.5..2.0), rng.random_range(0.5..2.0), rng.random_range(0.5..2.0)];
            let outer = parallelepiped(big[0], big[1], big[2]);
            let size = rng.random_range(0.02..0.3);
            let inner = cloud_hull(&mut rng, 16, size);
            let frame = pose((unit(&mut rng) * 3.0).into(), rot(&mut rng));
            let r = inner.magnitude();
            let c: Vec<f64> = (0..3).map(|i| rng.random_range(-0.9..0.9) * (big[i] - r).max(0.0)).collect();
            let p_inner = frame * pose([c[0], c[1], c[2]], rot(&mut rng));
            if swap {
                push(&mut v, &mut rng, format!("{id}/{k}"), &inner, p_inner, &outer, frame);
            } else {
                push(&mut v, &mut rng, format!("{id}/{k}"), &outer, frame, &inner, p_inner);
            }
        }
        fams.push(PenFamily { name, robot: false, cases: v });
    }

    let mut v = Vec::new();
    for k in 0..n {
        let (a, b) = (cloud_hull(&mut rng, 20, 1.0), cloud_hull(&mut rng, 20, 1.0));
        let base = Translation3::new(1e6, -1e6, 5e5);
        let pa = base * pose([0.0; 3], rot(&mut rng));
        let pb = base * pose((unit(&mut rng) * rng.random_range(0.0..1.0)).into(), rot(&mut rng));
        let depth = a.size().max(b.size()) * 10f64.powf(rng.random_range(-3.0..-0.5));
        let pb = moved_past_contact(&a, &pa, &b, &pb, depth).unwrap_or(pb);
        push(&mut v, &mut rng, format!("pen-offset/{k}"), &a, pa, &b, pb);
    }
    fams.push(PenFamily { name: "offset 1e6, overlapping random hulls", robot: false, cases: v });

    let dense_a = dense_hull(1200, [0.5, 0.35, 0.25]);
    let mut v = Vec::new();
    for k in 0..n {
        let b = cloud_hull(&mut rng, 40, 0.3);
        let pa = pose([0.0; 3], rot(&mut rng));
        let pb = pose((unit(&mut rng) * rng.random_range(0.3..0.7)).into(), rot(&mut rng));
        let depth = 10f64.powf(rng.random_range(-4.0..-1.0));
        let pb = moved_past_contact(&dense_a, &pa, &b, &pb, depth).unwrap_or(pb);
        push(&mut v, &mut rng, format!("pen-dense/{k}"), &dense_a, pa, &b, pb);
    }
    fams.push(PenFamily { name: "dense hull (1200 vertices) and a 40-point hull", robot: false, cases: v });

    let dense_b = dense_hull(1000, [0.3, 0.45, 0.2]);
    let mut v = Vec::new();
    for k in 0..(if quick { 2 } else { 16 }) {
        let pa = pose([0.0; 3], rot(&mut rng));
        let pb = pose((unit(&mut rng) * rng.random_range(0.2..0.6)).into(), rot(&mut rng));
        let depth = 10f64.powf(rng.random_range(-4.0..-1.0));
        let pb = moved_past_contact(&dense_a, &pa, &dense_b, &pb, depth).unwrap_or(pb);
        push(&mut v, &mut rng, format!("pen-dense2/{k}"), &dense_a, pa, &dense_b, pb);
    }
    fams.push(PenFamily { name: "dense hulls, 1200 and 1000 vertices", robot: false, cases: v });
    fams
}

/// A reference signed distance and direction.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PenRef {
    pub(crate) sd: f64,
    pub(crate) normal: Vector3<f64>,
    /// The optimal direction is unique (no other candidate direction more than `WRONG_ANGLE` away
    /// reaches the depth within `WRONG · L`): then normals are compared by angle, else by the depth
    /// they achieve.
    pub(crate) unique: bool,
    pub(crate) source: &'static str,
}

/// Brute-force support overlap `h_A(u) + h_B(-u)` in the world frame (the depth achieved along
/// `u`; minus the width of the separating slab when negative).
pub(crate) fn overlap_along(c: &Case, u: &Vector3<f64>) -> f64 {
    let h = |body: &ConvexPolyhedron, p: &Isometry3<f64>, u: &Vector3<f64>| {
        body.vertices().iter().map(|v| u.dot(&(p * v).coords)).fold(f64::NEG_INFINITY, f64::max)
    };
    h(&c.a, &c.pa, u) + h(&c.b, &c.pb, &(-u))
}

/// The least support overlap over the oracle's candidate directions (every face normal, every
/// edge-pair cross product, both signs) more than `WRONG_ANGLE` away from `best`.
fn second_best(c: &Case, best: &Vector3<f64>) -> f64 {
    let va: Vec<Vector3<f64>> = c.a.vertices().iter().map(|p| (c.pa * p).coords).collect();
    let vb: Vec<Vector3<f64>> = c.b.vertices().iter().map(|p| (c.pb * p).coords).collect();
    let h = |pts: &[Vector3<f64>], u: &Vector3<f64>| pts.iter().map(|p| u.dot(p)).fold(f64::NEG_INFINITY, f64::max);
    let cos_limit = WRONG_ANGLE.cos();
    let mut least = f64::INFINITY;
    let mut try_dir = |u: Vector3<f64>| {
        let len = u.norm();
        if len == 0.0 || !len.is_finite() {
            return;
        }
        let u = u / len;
        if u.dot(best) > cos_limit {
            return;
        }
        least = least.min(h(&va, &u) + h(&vb, &(-u)));
    };
    for f in 0..c.a.num_faces() as u32 {
        try_dir(c.pa.rotation * c.a.plane(f).normal);
    }
    for g in 0..c.b.num_faces() as u32 {
        try_dir(-(c.pb.rotation * c.b.plane(g).normal));
    }
    let edges = |body: &ConvexPolyhedron, p: &Isometry3<f64>| {
        let mut out = Vec::new();
        for i in 0..body.num_vertices() as u32 {
            for &j in body.vertex_neighbors(i) {
                if i < j {
                    out.push(p.rotation * (body.vertex(j) - body.vertex(i)));
                }
            }
        }
        out
    };
    let (ea, eb) = (edges(&c.a, &c.pa), edges(&c.b, &c.pb));
    for x in &ea {
        for y in &eb {
            let cr = x.cross(y);
            try_dir(cr);
            try_dir(-cr);
        }
    }
    least
}

pub(crate) fn pen_reference(c: &Case) -> Result<PenRef, String> {
    let cost = c.a.num_edges() * c.b.num_edges() * (c.a.num_vertices() + c.b.num_vertices());
    let l = pen_scale(c);
    if cost <= ORACLE_BUDGET {
        let o = exhaustive_distance(&c.a, &c.pa, &c.b, &c.pb);
        if !o.status.penetrates() {
            return Ok(PenRef { sd: o.distance, normal: o.normal, unique: false, source: "oracle" });
        }
        let (depth, dir) = exhaustive_depth(&c.a, &c.pa, &c.b, &c.pb);
        let unique = second_best(c, &dir) > depth + WRONG * l;
        return Ok(PenRef { sd: -depth, normal: dir, unique, source: "oracle" });
    }
    let r = qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &QueryParams::default(), None);
    let cert = certify(&c.a, &c.pa, &c.b, &c.pb, &r);
    if !cert.holds {
        return Err(format!("{}: the QLDPA reference is not certified: {:?}", c.id, cert.failure));
    }
    let source = if !r.status.penetrates() {
        "certified QLDPA (slab)"
    } else if c.a.num_edges() * c.b.num_edges() <= CERTIFY_SCAN_BUDGET {
        "certified QLDPA (candidate scan)"
    } else {
        "certified QLDPA (inner polytope)"
    };
    Ok(PenRef { sd: r.signed_distance, normal: r.normal, unique: false, source })
}

/// One method on one penetration case.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PenMeasured {
    pub(crate) time_ns: f64,
    pub(crate) sd: f64,
    pub(crate) normal: Vector3<f64>,
    /// Panicked, returned nothing for overlapping bodies, or (QLDPA) ended without a proof.
    pub(crate) failed: bool,
    pub(crate) depth_exit: Option<DepthExit>,
}

impl PenMeasured {
    fn failure(time_ns: f64) -> Self {
        PenMeasured { time_ns, sd: f64::NAN, normal: Vector3::repeat(f64::NAN), failed: true, depth_exit: None }
    }
}

/// The penetration methods: QLDPA cold and tracked, parry3d-f64 EPA, Coal EPA.
pub(crate) const PEN_METHODS: [Method; 4] = [Method::QldpaCold, Method::QldpaWarm, Method::ParryEpa, Method::Coal];

pub(crate) fn pen_name(m: Method) -> &'static str {
    match m {
        Method::QldpaCold => "QLDPA",
        Method::QldpaWarm => "QLDPA tracked",
        Method::ParryEpa => "parry3d-f64 EPA",
        Method::Coal => "Coal EPA (Python)",
        _ => m.name(),
    }
}

fn caught<T>(f: impl FnOnce() -> T) -> Option<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).ok()
}

pub(crate) fn measure_pen(
    pc: &PenCase,
    timer: &Timer,
    coal_times: &CoalResults,
    coal: &CoalSigned,
) -> BTreeMap<Method, PenMeasured> {
    let c = &pc.case;
    let p = QueryParams::default();
    let mut out = BTreeMap::new();
    let qldpa = |warm: Option<WarmStart>| {
        caught(|| {
            let r = qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, warm);
            let t = timer.time(|| {
                black_box(qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, warm));
            });
            PenMeasured {
                time_ns: t,
                sd: r.signed_distance,
                normal: r.normal,
                failed: !r.is_exact(),
                depth_exit: r.depth.map(|d| d.exit),
            }
        })
        .unwrap_or(PenMeasured::failure(f64::NAN))
    };
    out.insert(Method::QldpaCold, qldpa(None));
    let warm = caught(|| WarmStart::from(&qldpa_distance(&c.a, &c.pa, &c.b, &pc.prev_pb, &p, None)));
    out.insert(Method::QldpaWarm, warm.map_or(PenMeasured::failure(f64::NAN), |w| qldpa(Some(w))));
    if let Some(s) = parry_shapes(c) {
        let (p1, p2) = (pose64(&c.pa), pose64(&c.pb));
        let prediction = c.scale();
        let m = caught(|| {
            let r = parry3d_f64::query::contact(&p1, &s.a64, &p2, &s.b64, prediction);
            let t = timer.time(|| {
                black_box(parry3d_f64::query::contact(&p1, &s.a64, &p2, &s.b64, prediction).ok());
            });
            match r {
                Ok(Some(k)) => PenMeasured {
                    time_ns: t,
                    sd: k.dist,
                    normal: Vector3::new(k.normal1.x, k.normal1.y, k.normal1.z),
                    failed: false,
                    depth_exit: None,
                },
                // `None` within the prediction distance: EPA gave up ("everything failed").
                _ => PenMeasured::failure(t),
            }
        });
        out.insert(Method::ParryEpa, m.unwrap_or(PenMeasured::failure(f64::NAN)));
    } else {
        out.insert(Method::ParryEpa, PenMeasured::failure(f64::NAN));
    }
    match (coal_times.get(&c.id), coal.get(&c.id)) {
        (Some(&(_, t)), Some(&(sd, n))) if !t.is_nan() => {
            out.insert(Method::Coal, PenMeasured { time_ns: t, sd, normal: n, failed: false, depth_exit: None });
        }
        (Some(_), _) => {
            out.insert(Method::Coal, PenMeasured::failure(f64::NAN));
        }
        _ => {}
    }
    out
}

/// Per family and method: wrong depth / wrong direction / NaN or failure, and the errors.
#[derive(Default, Clone)]
pub(crate) struct PenTally {
    pub(crate) cases: usize,
    pub(crate) wrong_depth: usize,
    pub(crate) wrong_dir: usize,
    pub(crate) failed: usize,
    /// |sd - sd_ref| / L of the results that did not fail.
    pub(crate) errors: Vec<f64>,
    pub(crate) times: Vec<f64>,
    pub(crate) polytope: usize,
    pub(crate) scan: usize,
}

pub(crate) struct PenFamilyResult {
    pub(crate) name: &'static str,
    pub(crate) robot: bool,
    pub(crate) n: usize,
    pub(crate) sources: Vec<&'static str>,
    pub(crate) unique: usize,
    /// Least and largest reference depth (minus the signed distance).
    pub(crate) depth_range: (f64, f64),
    pub(crate) per_method: BTreeMap<Method, PenTally>,
}

/// Every family measured, with the references; `findings` collects reference failures and
/// QLDPA's wrong results (with the case, for a reproducer).
pub(crate) fn run_penetration(
    fams: &[PenFamily],
    timer: &Timer,
    coal_times: &CoalResults,
    coal: &CoalSigned,
    findings: &mut Vec<String>,
    csv: &mut String,
    progress: &dyn Fn(&str),
) -> Vec<PenFamilyResult> {
    let mut out = Vec::new();
    csv.push_str("family,case,reference,sd_ref,unique,method,time_ns,sd,error_over_l,failed,depth_exit\n");
    for fam in fams {
        let mut res = PenFamilyResult {
            name: fam.name,
            robot: fam.robot,
            n: 0,
            sources: Vec::new(),
            unique: 0,
            depth_range: (f64::INFINITY, f64::NEG_INFINITY),
            per_method: BTreeMap::new(),
        };
        for pc in &fam.cases {
            let c = &pc.case;
            let reference = match pen_reference(c) {
                Ok(r) => r,
                Err(e) => {
                    findings.push(format!("{e}\n{}", reproducer(c)));
                    continue;
                }
            };
            res.n += 1;
            if !res.sources.contains(&reference.source) {
                res.sources.push(reference.source);
            }
            res.unique += reference.unique as usize;
            res.depth_range = (res.depth_range.0.min(-reference.sd), res.depth_range.1.max(-reference.sd));
            let l = pen_scale(c);
            for (m, x) in measure_pen(pc, timer, coal_times, coal) {
                csv.push_str(&format!(
                    "\"{}\",{},{},{:e},{},{},{:.0},{:e},{:e},{},{:?}\n",
                    fam.name,
                    c.id,
                    reference.source,
                    reference.sd,
                    reference.unique,
                    pen_name(m),
                    x.time_ns,
                    x.sd,
                    (x.sd - reference.sd).abs() / l,
                    x.failed,
                    x.depth_exit
                ));
                let t = res.per_method.entry(m).or_default();
                t.cases += 1;
                if x.time_ns.is_finite() {
                    t.times.push(x.time_ns);
                }
                match x.depth_exit {
                    Some(DepthExit::PolytopeConverged) => t.polytope += 1,
                    Some(DepthExit::CandidateScan) => t.scan += 1,
                    _ => {}
                }
                if x.failed || !x.sd.is_finite() || !x.normal.iter().all(|v| v.is_finite()) {
                    t.failed += 1;
                    if matches!(m, Method::QldpaCold | Method::QldpaWarm) {
                        findings.push(format!("{}: {} failed: {x:?}\n{}", c.id, pen_name(m), reproducer(c)));
                    }
                    continue;
                }
                let err = (x.sd - reference.sd).abs() / l;
                t.errors.push(err);
                let depth_wrong = err > WRONG;
                let dir_wrong = if (x.normal.norm() - 1.0).abs() > 1e-9 {
                    true
                } else if reference.unique {
                    x.normal.normalize().dot(&reference.normal).clamp(-1.0, 1.0).acos() > WRONG_ANGLE
                } else {
                    (overlap_along(c, &x.normal.normalize()) + reference.sd).abs() > WRONG * l
                };
                t.wrong_depth += depth_wrong as usize;
                t.wrong_dir += dir_wrong as usize;
                if (depth_wrong || dir_wrong) && matches!(m, Method::QldpaCold | Method::QldpaWarm) {
                    findings.push(format!(
                        "{}: {} signed distance {:e}, normal {:?}; reference ({}) {:e}, normal {:?} (unique: {})\n{}",
                        c.id,
                        pen_name(m),
                        x.sd,
                        x.normal,
                        reference.source,
                        reference.sd,
                        reference.normal,
                        reference.unique,
                        reproducer(c)
                    ));
                }
            }
        }
        progress(&format!("  penetration: {}", fam.name));
        out.push(res);
    }
    out
}

/// The case as a `link_distance query` JSON line (vertices in each body's frame, poses
/// [x, y, z, qx, qy, qz, qw]), for a reproducer.
pub(crate) fn reproducer(c: &Case) -> String {
    let verts = |b: &ConvexPolyhedron| b.vertices().iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
    let pose = |p: &Isometry3<f64>| {
        let q = p.rotation.quaternion();
        vec![p.translation.x, p.translation.y, p.translation.z, q.i, q.j, q.k, q.w]
    };
    serde_json::json!({"id": c.id, "a": {"vertices": verts(&c.a)}, "b": {"vertices": verts(&c.b)}, "pose_a": pose(&c.pa), "pose_b": pose(&c.pb)}).to_string()
}

/// A tracked overlap: Panda link0 and link5 hulls overlapping by 0.1–3.9 mm while B slides and
/// turns, `steps` poses (the situation of the issue: a bag's link 0 and link 5 overlapping by up
/// to 4 mm for 150 ms).
pub(crate) fn tracked_overlap(quick: bool, hulls: &[(String, ConvexPolyhedron)]) -> Vec<Case> {
    let find = |n: &str| hulls.iter().find(|(m, _)| m == n).map(|(_, h)| h.clone());
    let (Some(a), Some(b)) = (find("link0"), find("link5")) else { return Vec::new() };
    let pa = pose([0.0; 3], [0.2, -0.4, 0.1]);
    let pb0 = pose([0.0; 3], [1.1, 0.3, -0.7]);
    let shift = Vector3::new(0.9, 0.2, 0.3).normalize() * 0.5 * (a.size() + b.size()) * 0.9
        - ((pb0 * b.centroid()) - (pa * a.centroid()));
    let pb0 = Translation3::from(shift) * pb0;
    let r = qldpa_distance(&a, &pa, &b, &pb0, &QueryParams::default(), None);
    if r.status != ContactStatus::Separated {
        return Vec::new();
    }
    let n = r.normal;
    let e1 = n.cross(&if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
    let e2 = n.cross(&e1);
    let steps = if quick { 20 } else { 300 };
    (0..steps)
        .map(|k| {
            let s = k as f64 / steps as f64 * std::f64::consts::TAU;
            let depth = 2e-3 + 1.9e-3 * (3.0 * s).sin();
            let slide = e1 * 5e-3 * s.cos() + e2 * 5e-3 * s.sin();
            let turn = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.5) * 0.05 * s.sin());
            let pb = Translation3::from(-n * (r.distance + depth) + slide) * pb0 * turn;
            Case::new(format!("pen-track/{k}"), &a, pa, &b, pb)
        })
        .collect()
}
