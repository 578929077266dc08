//! URDF primitives as point sets whose convex hull **contains** the true shape.
//!
//! - box: its 8 corners (exact, error 0);
//! - cylinder (axis z, centred): a prism over the regular `n`-gon circumscribed about the circle
//!   (vertices at `r / cos(π/n)`), `n` the smallest with `r / cos(π/n) - r <= tolerance`;
//! - sphere: the hull of a cube-sphere grid of directions, scaled so that its *nearest* face plane
//!   is at distance `r` from the centre (so the ball is inside), grid refined until the farthest
//!   vertex is at most `r + tolerance` away;
//! - capsule (axis z; `length` is the cylinder part, between the sphere centres, as in SDF and
//!   hpp-fcl): the two spheres' point sets at `z = ±length/2`.
//!
//! So every polyhedron `P` satisfies `shape ⊆ P ⊆ shape ⊕ B(error)` with `error <= tolerance`:
//! a distance computed between such polyhedra is never larger than the true clearance between the
//! shapes, and at most the sum of the two errors smaller.
//!
//! Bounds: every dimension is a coordinate ([`crate::limits::check_coordinate`]), and a primitive
//! whose tolerance would need more than [`MAX_PRIMITIVE_POINTS`] points is refused *before* any
//! point is made, with the count it would need and a tolerance that fits. Without that bound a
//! `tolerance: 1e-9` sphere refined its grid with no end in sight while memory grew.

use nalgebra::{Point3, Vector3};

use crate::geometry::convex_hull;
use crate::limits::{check_coordinate, CoordinateError};

/// Most points a sphere, cylinder or capsule polyhedron may have (a capsule counts both of its
/// half-spheres' point sets). A sphere of radius 1 m fits within 0.1 mm; the hull of this many
/// points on a sphere takes well under a second.
pub const MAX_PRIMITIVE_POINTS: usize = 50_000;

/// Most points of a cylinder (two circumscribed polygons of half as many sides). Points on two
/// circles are the hull builder's hard case: its time grows with about the square of their
/// number (28 000 points: 3.6 s and 170 MB, and several primitives build in parallel). A
/// cylinder of radius 0.1 m fits within 5e-8 m, one of 3 m within 1.4e-6 m.
pub const MAX_CYLINDER_POINTS: usize = 8_192;

/// Why a primitive could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrimitiveError {
    #[error("{shape} {field} must be a finite number >= 0, got {value}")]
    Negative { shape: &'static str, field: &'static str, value: f64 },
    #[error("{shape} {field}: {source}")]
    Coordinate { shape: &'static str, field: &'static str, source: CoordinateError },
    #[error(
        "a {shape} of radius {radius} m within the tolerance {tolerance:e} m needs {needed} points, over the \
         limit of {limit} (docs/reliability.md); a tolerance of {fits:.1e} m or more fits"
    )]
    TooManyPoints { shape: &'static str, radius: f64, tolerance: f64, needed: u64, limit: usize, fits: f64 },
    #[error("{shape} radius must be > 0, got {value}")]
    ZeroRadius { shape: &'static str, value: f64 },
    #[error("the approximation tolerance must be a finite number > 0, got {0}")]
    Tolerance(f64),
    #[error("cannot build the sphere approximation: {0}")]
    Hull(String),
}

/// A primitive's points (primitive frame) and the bound on how far the hull reaches beyond the
/// true shape.
#[derive(Clone, Debug)]
pub struct PrimitivePoints {
    pub points: Vec<Point3<f64>>,
    /// `P ⊆ shape ⊕ B(error)`; 0 for a box.
    pub error: f64,
}

fn check_dim(shape: &'static str, field: &'static str, v: f64) -> Result<(), PrimitiveError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(PrimitiveError::Negative { shape, field, value: v });
    }
    check_coordinate(v).map_err(|source| PrimitiveError::Coordinate { shape, field, source })?;
    Ok(())
}

fn check_radius(shape: &'static str, r: f64) -> Result<(), PrimitiveError> {
    check_dim(shape, "radius", r)?;
    if r > 0.0 {
        Ok(())
    } else {
        Err(PrimitiveError::ZeroRadius { shape, value: r })
    }
}

fn check_tol(tol: f64) -> Result<(), PrimitiveError> {
    if tol.is_finite() && tol > 0.0 {
        Ok(())
    } else {
        Err(PrimitiveError::Tolerance(tol))
    }
}

/// Corners of a box of full extents `size`, centred at the origin.
pub fn box_points(size: [f64; 3]) -> Result<PrimitivePoints, PrimitiveError> {
    for (i, f) in ["size x", "size y", "size z"].into_iter().enumerate() {
        check_dim("box", f, size[i])?;
    }
    let h = Vector3::new(size[0], size[1], size[2]) * 0.5;
    let points = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    Ok(PrimitivePoints { points, error: 0.0 })
}

/// Number of sides of the circumscribed regular polygon that keeps `r/cos(π/n) - r <= tol`
/// (at least 3; saturating at `u64::MAX` for a tolerance too small to meet).
pub fn cylinder_sides(radius: f64, tol: f64) -> u64 {
    // cos(π/n) >= r/(r+tol)  <=>  π/n <= acos(1/(1+ρ)) = atan(sqrt(ρ(2+ρ))), ρ = tol/r: the atan
    // form keeps its precision when ρ is tiny (where 1/(1+ρ) rounds to 1 and acos gives 0).
    let rel = tol / radius;
    let half_angle = (rel * (2.0 + rel)).sqrt().atan();
    // No tolerance left (0, negative or NaN): no polygon meets it.
    if half_angle.is_nan() || half_angle <= 0.0 {
        return u64::MAX;
    }
    let n = (std::f64::consts::PI / half_angle).ceil();
    // `as` saturates.
    (n as u64).max(3)
}

/// Smallest tolerance (about) that `points` points of a shape of `radius` can meet, for the
/// refusal message: `ρ ≈ angle² / 2` with the given angular step per point count.
fn fitting_tolerance(radius: f64, half_angle: f64) -> f64 {
    round_up_two_digits(radius * (1.0 / half_angle.cos() - 1.0) * 1.01)
}

/// `x` rounded *up* to two significant digits, so that the value printed (`{:.1e}`) is one that
/// fits, not one just below it.
fn round_up_two_digits(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let unit = 10f64.powi(x.log10().floor() as i32 - 1);
    let up = (x / unit).ceil() * unit;
    // Printing rounds to nearest: nudge past a representation just below the decimal value.
    up * (1.0 + 1e-12)
}

/// Safety factor against rounding: coordinates are pushed out by this relative amount.
const OUTWARD: f64 = 1.0 + 1e-12;

/// Prism over the circumscribed `n`-gon, axis z, centred, for a cylinder of `radius` and `length`.
pub fn cylinder_points(radius: f64, length: f64, tol: f64) -> Result<PrimitivePoints, PrimitiveError> {
    check_radius("cylinder", radius)?;
    check_dim("cylinder", "length", length)?;
    check_tol(tol)?;
    // The sides meet what is left of the tolerance after the outward push (up to
    // `(OUTWARD - 1) · 2r` for the polygon's `big_r <= 2r`); nothing left: refused just below.
    let n = cylinder_sides(radius, tol - 2.0 * (OUTWARD - 1.0) * radius);
    if n.saturating_mul(2) > MAX_CYLINDER_POINTS as u64 {
        let max_sides = (MAX_CYLINDER_POINTS / 2) as f64;
        return Err(PrimitiveError::TooManyPoints {
            shape: "cylinder",
            radius,
            tolerance: tol,
            needed: n.saturating_mul(2),
            limit: MAX_CYLINDER_POINTS,
            fits: fitting_tolerance(radius, std::f64::consts::PI / max_sides),
        });
    }
    let n = n as usize;
    let big_r = radius / (std::f64::consts::PI / n as f64).cos() * OUTWARD;
    let mut points = Vec::with_capacity(2 * n);
    for z in [-0.5 * length, 0.5 * length] {
        for k in 0..n {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            points.push(Point3::new(big_r * a.cos(), big_r * a.sin(), z));
        }
    }
    Ok(PrimitivePoints { points, error: big_r - radius })
}

/// Unit directions of a cube-sphere grid with `n × n` cells a cube face (tangent-warped so the
/// cells are close to equal in angle).
fn cube_sphere_directions(n: usize) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(6 * (n + 1) * (n + 1));
    let t = |i: usize| ((i as f64 / n as f64) * 2.0 - 1.0) * std::f64::consts::FRAC_PI_4;
    for face in 0..6 {
        for i in 0..=n {
            for j in 0..=n {
                let (u, w) = (t(i).tan(), t(j).tan());
                let d = crate::geometry::polyhedron::cube_direction(face, u, w);
                out.push(d.normalize());
            }
        }
    }
    // Cube edges are shared by two faces: drop the copies (equal up to rounding).
    let mut seen = std::collections::HashSet::new();
    out.retain(|d| seen.insert([(d.x * 1e9).round() as i64, (d.y * 1e9).round() as i64, (d.z * 1e9).round() as i64]));
    out
}

/// Unit-sphere points and the *verified* inradius of their hull (distance from the centre to
/// the nearest face plane), for grid size `n`.
fn unit_sphere_grid(n: usize) -> Result<(Vec<Point3<f64>>, f64), PrimitiveError> {
    let pts: Vec<Point3<f64>> = cube_sphere_directions(n).into_iter().map(Point3::from).collect();
    let hull = convex_hull(&pts).map_err(|e| PrimitiveError::Hull(e.to_string()))?;
    // Each plane: n·x = offset with unit n and the centre (origin) inside: offset > 0 is its
    // distance. Take off the hull's rounding tolerance so the value is a safe lower bound.
    let h = hull.planes().iter().map(|p| p.offset).fold(f64::INFINITY, f64::min) - hull.tolerance();
    if !(h > 0.0 && h <= 1.0) {
        return Err(PrimitiveError::Hull(format!("unexpected inradius {h} of the unit grid {n}")));
    }
    Ok((pts, h))
}

/// Points of a polyhedron containing the ball of `radius` about the origin, within `tol` of it.
pub fn sphere_points(radius: f64, tol: f64) -> Result<PrimitivePoints, PrimitiveError> {
    check_radius("sphere", radius)?;
    check_tol(tol)?;
    sphere_points_unchecked("sphere", radius, tol, 1)
}

/// Points of the cube-sphere grid `n` (after the shared cube edges are merged).
fn sphere_grid_points(n: u64) -> u64 {
    n.saturating_mul(n).saturating_mul(6).saturating_add(2)
}

/// Largest grid whose point set (times `copies`: 2 for a capsule) stays within the limit.
fn largest_sphere_grid(copies: u64) -> u64 {
    let mut n = 1;
    while sphere_grid_points(n + 1) * copies <= MAX_PRIMITIVE_POINTS as u64 {
        n += 1;
    }
    n
}

/// Refuses grid `n` when its points (times `copies`) are over [`MAX_PRIMITIVE_POINTS`].
fn check_sphere_grid(shape: &'static str, radius: f64, tol: f64, n: u64, copies: u64) -> Result<(), PrimitiveError> {
    let needed = sphere_grid_points(n).saturating_mul(copies);
    if needed <= MAX_PRIMITIVE_POINTS as u64 {
        return Ok(());
    }
    let largest = largest_sphere_grid(copies);
    Err(PrimitiveError::TooManyPoints {
        shape,
        radius,
        tolerance: tol,
        needed,
        limit: MAX_PRIMITIVE_POINTS,
        fits: fitting_tolerance(radius, 1.11 / largest as f64),
    })
}

/// The sphere polyhedron; `copies` is how many times the caller will use its points (the
/// bound applies to the total).
fn sphere_points_unchecked(
    shape: &'static str,
    radius: f64,
    tol: f64,
    copies: u64,
) -> Result<PrimitivePoints, PrimitiveError> {
    // Relative error of the unit grid: 1/h - 1 ≈ θ²/2, θ ≈ 1.11 / n the cells' half-diagonal.
    let rel = tol / radius;
    let theta = (2.0 * rel).sqrt().min(1.0);
    // `as` saturates: a tolerance far too small gives u64::MAX, refused just below.
    let mut n = ((1.11 / theta).ceil() as u64).max(1);
    loop {
        check_sphere_grid(shape, radius, tol, n, copies)?;
        let (pts, h) = unit_sphere_grid(n as usize)?;
        // Scale so the nearest face plane is at `radius`: the ball is inside. The farthest points
        // are the vertices, at `scale` (unit vectors, up to rounding).
        let scale = radius / h * OUTWARD;
        let max_norm = pts.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let error = scale * max_norm - radius;
        if error <= tol {
            let points = pts.into_iter().map(|p| Point3::from(p.coords * scale)).collect();
            return Ok(PrimitivePoints { points, error });
        }
        n = (n as f64 * 1.25).ceil() as u64;
    }
}

/// Capsule of `radius` with a cylinder part of `length` along z, centred.
pub fn capsule_points(radius: f64, length: f64, tol: f64) -> Result<PrimitivePoints, PrimitiveError> {
    check_radius("capsule", radius)?;
    check_dim("capsule", "length", length)?;
    check_tol(tol)?;
    let s = sphere_points_unchecked("capsule", radius, tol, 2)?;
    let mut points = Vec::with_capacity(2 * s.points.len());
    for z in [-0.5 * length, 0.5 * length] {
        points.extend(s.points.iter().map(|p| p + Vector3::new(0.0, 0.0, z)));
    }
    Ok(PrimitivePoints { points, error: s.error })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_sides_meet_the_tolerance() {
        for (r, tol) in [(0.05, 1e-3), (1.0, 1e-4), (0.01, 1e-2)] {
            let n = cylinder_sides(r, tol);
            let err = r / (std::f64::consts::PI / n as f64).cos() - r;
            let n = n as usize;
            assert!(err <= tol * (1.0 + 1e-9), "r {r} tol {tol} n {n} err {err}");
            if n > 3 {
                let err_prev = r / (std::f64::consts::PI / (n - 1) as f64).cos() - r;
                assert!(err_prev > tol, "n {n} is not the smallest");
            }
        }
    }

    #[test]
    fn bad_dimensions_are_errors() {
        assert!(matches!(sphere_points(0.0, 1e-3), Err(PrimitiveError::ZeroRadius { .. })));
        assert!(matches!(cylinder_points(f64::NAN, 1.0, 1e-3), Err(PrimitiveError::Negative { .. })));
        assert!(matches!(box_points([1.0, -1.0, 1.0]), Err(PrimitiveError::Negative { .. })));
        assert!(matches!(capsule_points(0.1, 1.0, 0.0), Err(PrimitiveError::Tolerance(_))));
        assert!(matches!(sphere_points(1e300, 1e-3), Err(PrimitiveError::Coordinate { field: "radius", .. })));
        assert!(matches!(box_points([1.0, 2e6, 1.0]), Err(PrimitiveError::Coordinate { field: "size y", .. })));
        assert!(matches!(cylinder_points(0.1, 1e7, 1e-3), Err(PrimitiveError::Coordinate { field: "length", .. })));
    }

    #[test]
    fn grid_point_count_is_exact() {
        for n in [1u64, 2, 5, 17, 40] {
            assert_eq!(cube_sphere_directions(n as usize).len() as u64, sphere_grid_points(n), "grid {n}");
        }
    }

    /// The tolerance a refusal proposes is one that is accepted, for every shape.
    #[test]
    fn the_proposed_tolerance_fits() {
        for r in [0.01, 1.0, 1e5] {
            let fits = |e: PrimitiveError| match e {
                PrimitiveError::TooManyPoints { fits, needed, limit, .. } => {
                    assert!(needed > limit as u64);
                    fits
                }
                other => panic!("{other}"),
            };
            let printed = |t: f64| format!("{t:.1e}").parse::<f64>().unwrap();
            let fits = |e: PrimitiveError| {
                let t = fits(e);
                assert!(printed(t) >= t * (1.0 - 1e-9), "{t} is printed as {}", printed(t));
                printed(t)
            };
            let t = fits(sphere_points(r, r * 1e-9).unwrap_err());
            assert!(sphere_points(r, t).unwrap().points.len() <= MAX_PRIMITIVE_POINTS);
            let t = fits(capsule_points(r, 1.0, r * 1e-9).unwrap_err());
            assert!(capsule_points(r, 1.0, t).unwrap().points.len() <= MAX_PRIMITIVE_POINTS);
            let t = fits(cylinder_points(r, 1.0, r * 1e-12).unwrap_err());
            assert!(cylinder_points(r, 1.0, t).unwrap().points.len() <= MAX_CYLINDER_POINTS);
        }
    }
}
