//! Stage 7: candidate bodies built from loops of representatives, the check each candidate must
//! pass, and the choice among them.

use nalgebra::Point3;

use crate::geometry::polyhedron::{BodyKind, ConvexPolyhedron, Slack, TopologyError};

use super::error::{body_error, HullError};
use super::input::Work;
use super::NONE;

/// Slack (in tolerances) with which a finished body is accepted, on top of each face's plane
/// error ([`Slack::with_plane_error`]): what callers validate with. The float planes of
/// [`ConvexPolyhedron`] (Newell's method) carry an error of about
/// `eps * magnitude * length / width` for a face, so genuinely skinny faces need this room.
const CHECK_SLACK: f64 = 4.0;

/// Builds a body from loops of representative ids: keeps only the representatives used,
/// numbered in representative order, with their original (bitwise) coordinates.
pub(super) fn build_body(
    points: &[Point3<f64>],
    work: &Work,
    kind: BodyKind,
    mut loops: Vec<Vec<u32>>,
) -> Result<ConvexPolyhedron, TopologyError> {
    let mut new_id = vec![NONE; work.pts.len()];
    for l in &loops {
        for &v in l {
            new_id[v as usize] = 0;
        }
    }
    let mut vertices = Vec::new();
    for (r, id) in new_id.iter_mut().enumerate() {
        if *id == 0 {
            *id = vertices.len() as u32;
            vertices.push(points[work.orig[r] as usize]);
        }
    }
    for l in &mut loops {
        for v in l.iter_mut() {
            *v = new_id[*v as usize];
        }
    }
    ConvexPolyhedron::from_faces(kind, vertices, &loops)
}

pub(super) fn point_body(points: &[Point3<f64>], work: &Work) -> Result<ConvexPolyhedron, HullError> {
    Ok(build_body(points, work, BodyKind::Point, vec![vec![0]])?)
}

pub(super) fn segment_body(
    points: &[Point3<f64>],
    work: &Work,
    lo: u32,
    hi: u32,
) -> Result<ConvexPolyhedron, HullError> {
    Ok(build_body(points, work, BodyKind::Segment, vec![vec![lo, hi]])?)
}

/// Keeps the best of a sequence of candidate bodies: the first whose excess (measured by
/// [`ConvexPolyhedron::check`] with plane errors granted) is within [`CHECK_SLACK`] wins;
/// otherwise the one with the smallest excess (its faces are as exact as the input allows, only
/// the float planes of skinny faces are off); structural failures are remembered for the error
/// report.
#[derive(Default)]
pub(super) struct BestBody {
    best: Option<(f64, ConvexPolyhedron)>,
    last_err: Option<TopologyError>,
}

impl BestBody {
    /// Offers a candidate; `true` if it is good enough to stop.
    pub(super) fn offer(&mut self, candidate: Result<ConvexPolyhedron, TopologyError>) -> bool {
        let poly = match candidate {
            Ok(poly) => poly,
            Err(e) => {
                self.last_err = Some(e);
                return false;
            }
        };
        // Infinite slack: measure only, so that failing candidates can be ranked.
        match poly.check(Slack::with_plane_error(f64::INFINITY)) {
            Ok(x) => {
                let good = x <= CHECK_SLACK;
                if self.best.as_ref().is_none_or(|(bx, _)| x < *bx) {
                    self.best = Some((x, poly));
                }
                good
            }
            Err(e) => {
                self.last_err = Some(e);
                false
            }
        }
    }

    pub(super) fn finish(self, work: &Work) -> Result<ConvexPolyhedron, HullError> {
        match self.best {
            Some((_, poly)) => Ok(poly),
            None => Err(body_error(work, self.last_err.unwrap_or(TopologyError::DegenerateNormal { face: 0 }))),
        }
    }
}
