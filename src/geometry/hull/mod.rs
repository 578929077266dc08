//! Robust 3D convex hull of a point cloud, returned as a [`ConvexPolyhedron`].
//!
//! Pipeline (each stage is a file of this folder, named in brackets):
//! 1. **Input check** (`input`): empty input and non-finite coordinates are errors.
//! 2. **Working coordinates** (`input`): the cloud is scaled by a power of two (exact) so that
//!    its largest coordinate lies in `[0.5, 1)`, and snapped to multiples of `2^-80` (which
//!    moves only coordinates far below the tolerance). On these coordinates Shewchuk's adaptive
//!    predicates can neither overflow nor underflow, so every orientation test is *exact*,
//!    whatever the magnitude of the input.
//! 3. **Welding** (`input`): points closer than the tolerance `tol = ROUNDING_FACTOR *
//!    max(magnitude, extent)` (the formula of [`ConvexPolyhedron`]) are merged, with a sort on a
//!    grid of cell size `2 tol` (O(n log n)).
//! 4. **Dimension detection** (`dimension`) with the same tolerance: a point, a segment, a flat
//!    polygon (all points in a slab of width `2 tol`, hulled exactly in 2D by `flat`), or a
//!    solid.
//! 5. **Solid** (`quickhull`): Quickhull in which every visibility decision is the exact
//!    `orient3d` predicate, so the triangulation is always a consistent convex surface. A point
//!    that provably lies within two tolerances of the current hull (small height above a face,
//!    plus float error bound, and an exact test that it projects into that face) is dropped
//!    instead of becoming a vertex; that keeps nearly coplanar clouds cheap and their faces clean.
//! 6. **Face merging** (`merge`, `simplify`): coplanar triangles (within `tol`) are merged into
//!    convex polygon faces by region growing; every region is checked (a disk, planar, convex)
//!    and regrown with *exact* coplanarity if the check fails. Vertices strictly inside a face
//!    disappear, and vertices that lie within `tol` of an edge between two faces are removed
//!    (Douglas–Peucker on the chain shared by the two faces).
//! 7. **Checks** (`validation`): the result is checked like [`ConvexPolyhedron::validate`] with
//!    slack 4 (Euler, planarity, convexity, outward normals), each face also granted its plane
//!    error (below); if a variant fails, a more conservative one is tried (no edge
//!    simplification, exact merging only, no merging at all).
//!
//! Every vertex of the result is a bitwise copy of an input point, and every input point lies
//! within a small multiple of the tolerance of the hull.
//!
//! **Skinny faces.** [`ConvexPolyhedron`] computes face planes with Newell's method in f64, whose
//! normal is off by about `eps * magnitude * perimeter / area` radians. For a face much longer
//! than wide (a rotated 1 x 0.001 rod, a needle triangle of a thin plate) that error exceeds
//! the fixed tolerance of `validate`, although the face is exact. The checks here grant each
//! face that numerical error (`ConvexPolyhedron::plane_angle_error`); such hulls are returned
//! (they are the exact hull) even though `validate(4.0)` may reject them.

mod dimension;
mod error;
mod flat;
mod input;
mod merge;
mod quickhull;
mod simplify;
#[cfg(test)]
mod tests;
mod validation;
mod vec3;

pub use error::HullError;

use nalgebra::Point3;

use super::polyhedron::{BodyKind, ConvexPolyhedron};
use dimension::{detect_dimension, Dimension};
use flat::polygon_body;
use input::{check_input, Work};
use merge::{MergeMode, Merger};
use quickhull::QuickHull;
use simplify::simplify_solid_faces;
use validation::{build_body, point_body, segment_body, BestBody};

/// Computes the convex hull of `points`.
///
/// The result's [`BodyKind`] follows the affine dimension of the cloud at rounding tolerance:
/// a single point, a segment (its two extreme points), a flat polygon (two faces with opposite
/// normals) or a solid with convex polygon faces. Hull vertices are bitwise copies of input
/// points. O(n log n) expected time.
pub fn convex_hull(points: &[Point3<f64>]) -> Result<ConvexPolyhedron, HullError> {
    check_input(points)?;
    let work = Work::new(points);
    match detect_dimension(&work) {
        Dimension::Point => point_body(points, &work),
        Dimension::Segment { lo, hi } => segment_body(points, &work, lo, hi),
        Dimension::Polygon { normal } => polygon_body(points, &work, normal),
        Dimension::Solid { simplex } => solid_body(points, &work, simplex),
    }
}

/// Sentinel for "no index".
const NONE: u32 = u32::MAX;

/// A solid: exact Quickhull, then face merging with progressively more conservative variants
/// until the body passes the checks.
fn solid_body(points: &[Point3<f64>], work: &Work, simplex: [u32; 4]) -> Result<ConvexPolyhedron, HullError> {
    let mut qh = QuickHull::new(&work.pts, work.tol);
    qh.init(simplex)?;
    qh.run()?;
    let mesh = qh.into_mesh()?;
    let mut merger = Merger::new(&work.pts, work.tol, &mesh);
    let mut best = BestBody::default();
    'variants: for mode in [MergeMode::Tolerance, MergeMode::Exact, MergeMode::Off] {
        let mut loops = merger.merge(mode);
        let simplified = mode != MergeMode::Off && simplify_solid_faces(&work.pts, work.tol, &mut loops);
        if best.offer(build_body(points, work, BodyKind::Solid, loops)) {
            break 'variants;
        }
        // Merging is deterministic: regrowing is cheaper than keeping an unsimplified copy.
        if simplified && best.offer(build_body(points, work, BodyKind::Solid, merger.merge(mode))) {
            break 'variants;
        }
    }
    best.finish(work)
}
