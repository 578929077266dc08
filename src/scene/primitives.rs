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

use nalgebra::{Point3, Vector3};

use crate::geometry::convex_hull;

/// Why a primitive could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrimitiveError {
    #[error("{shape} {field} must be a finite number >= 0, got {value}")]
    Negative { shape: &'static str, field: &'static str, value: f64 },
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
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(PrimitiveError::Negative { shape, field, value: v })
    }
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

/// Number of sides of the circumscribed regular polygon that keeps `r/cos(π/n) - r <= tol`.
pub fn cylinder_sides(radius: f64, tol: f64) -> usize {
    let c = radius / (radius + tol);
    let n = (std::f64::consts::PI / c.acos()).ceil();
    (n as usize).clamp(3, 1 << 16)
}

/// Safety factor against rounding: coordinates are pushed out by this relative amount.
const OUTWARD: f64 = 1.0 + 1e-12;

/// Prism over the circumscribed `n`-gon, axis z, centred, for a cylinder of `radius` and `length`.
pub fn cylinder_points(radius: f64, length: f64, tol: f64) -> Result<PrimitivePoints, PrimitiveError> {
    check_radius("cylinder", radius)?;
    check_dim("cylinder", "length", length)?;
    check_tol(tol)?;
    let n = cylinder_sides(radius, tol);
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
    sphere_points_unchecked(radius, tol)
}

fn sphere_points_unchecked(radius: f64, tol: f64) -> Result<PrimitivePoints, PrimitiveError> {
    // Relative error of the unit grid: 1/h - 1 ≈ θ²/2, θ ≈ 1.11 / n the cells' half-diagonal.
    let rel = tol / radius;
    let theta = (2.0 * rel).sqrt().min(1.0);
    let mut n = ((1.11 / theta).ceil() as usize).clamp(1, 512);
    loop {
        let (pts, h) = unit_sphere_grid(n)?;
        // Scale so the nearest face plane is at `radius`: the ball is inside. The farthest points
        // are the vertices, at `scale` (unit vectors, up to rounding).
        let scale = radius / h * OUTWARD;
        let max_norm = pts.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let error = scale * max_norm - radius;
        if error <= tol || n >= 512 {
            let points = pts.into_iter().map(|p| Point3::from(p.coords * scale)).collect();
            return Ok(PrimitivePoints { points, error });
        }
        n = (n as f64 * 1.25).ceil() as usize;
    }
}

/// Capsule of `radius` with a cylinder part of `length` along z, centred.
pub fn capsule_points(radius: f64, length: f64, tol: f64) -> Result<PrimitivePoints, PrimitiveError> {
    check_radius("capsule", radius)?;
    check_dim("capsule", "length", length)?;
    check_tol(tol)?;
    let s = sphere_points_unchecked(radius, tol)?;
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
    }
}
