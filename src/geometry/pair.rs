//! `PairFrame`: two bodies and their relative pose, with every computation done in A's local frame.
//!
//! Working in A's frame means a query only ever transforms the few B features it touches (a face's
//! vertices, a projected point), never a whole body: that is what keeps QLDPA sublinear in the
//! vertex count. Witness points go back to the world frame once, at the end.

use nalgebra::{Isometry3, Point3, Vector3};

use super::numerics::{point_segment, FEATURE_CLASSIFICATION, TOUCHING, WITNESS_FEATURE};
use super::penetration::{penetration, Penetration};
use super::polygon::{closest_point_on_polygon, polygon_distance, PolygonDistance};
use super::polyhedron::{BodyKind, ConvexPolyhedron, FaceId, Feature, Plane, VertexId, ROUNDING_FACTOR};
use super::result::{ContactStatus, DepthSeed, DistanceResult, Exit, QueryStats};

/// Faces of up to this many vertices are transformed into a stack buffer; larger ones use a heap
/// buffer kept in the frame (allocated at most once per frame).
const SMALL_FACE: usize = 32;

/// Moves to a nearer pair when a near-contact normal cannot be proven (see
/// [`PairFrame::pair_result_with_features`]).
const MAX_POLISH: usize = 4;

/// Two bodies placed in the world, seen from A's local frame.
pub(crate) struct PairFrame<'a> {
    a: &'a ConvexPolyhedron,
    b: &'a ConvexPolyhedron,
    /// A's local frame to world.
    pose_a: Isometry3<f64>,
    /// B's local frame to A's local frame.
    b_to_a: Isometry3<f64>,
    /// A's local frame to B's local frame.
    a_to_b: Isometry3<f64>,
    /// Rounding tolerance of the pair (absolute, A frame): coordinates of both bodies in A's frame
    /// are at most `a.magnitude() + b.magnitude() + |t_ab|`.
    tol: f64,
    /// Scratch for one face of B transformed into A's frame: faces of up to [`SMALL_FACE`]
    /// vertices use the array, larger ones the vector (allocated at most once per frame).
    small: [Point3<f64>; SMALL_FACE],
    large: Vec<Point3<f64>>,
    /// Where a penetration-depth computation of this pair starts (a warm start's seed).
    depth_seed: Option<DepthSeed>,
}

impl<'a> PairFrame<'a> {
    pub(crate) fn new(
        a: &'a ConvexPolyhedron,
        pose_a: &Isometry3<f64>,
        b: &'a ConvexPolyhedron,
        pose_b: &Isometry3<f64>,
    ) -> Self {
        let b_to_a = pose_a.inv_mul(pose_b);
        let a_to_b = b_to_a.inverse();
        let magnitude = a.magnitude().max(a.size()) + b.magnitude().max(b.size()) + b_to_a.translation.vector.norm();
        let tol = ROUNDING_FACTOR * magnitude.max(f64::MIN_POSITIVE);
        PairFrame {
            a,
            b,
            pose_a: *pose_a,
            b_to_a,
            a_to_b,
            tol,
            small: [Point3::origin(); SMALL_FACE],
            large: Vec::new(),
            depth_seed: None,
        }
    }

    /// Where this pair's penetration-depth computations start.
    #[inline]
    pub(crate) fn depth_seed(&self) -> Option<DepthSeed> {
        self.depth_seed
    }

    /// Starts penetration-depth computations of this pair from `seed` (see [`DepthSeed`]).
    pub(crate) fn with_depth_seed(mut self, seed: Option<DepthSeed>) -> Self {
        self.depth_seed = seed;
        self
    }

    /// Body A (its local frame is the frame of every computation).
    #[inline]
    pub(crate) fn a(&self) -> &'a ConvexPolyhedron {
        self.a
    }

    /// Body B.
    #[inline]
    pub(crate) fn b(&self) -> &'a ConvexPolyhedron {
        self.b
    }

    /// Rounding tolerance of the pair (absolute, A frame): what "on a plane" means for it.
    #[inline]
    pub(crate) fn tol(&self) -> f64 {
        self.tol
    }

    /// Distances at or below this are contact to rounding (see [`TOUCHING`]).
    #[inline]
    pub(crate) fn touching_tol(&self) -> f64 {
        TOUCHING * self.tol
    }

    /// Radius within which a witness point lies on a vertex or an edge when a result is
    /// assembled or proven (see [`WITNESS_FEATURE`]).
    #[inline]
    pub(crate) fn witness_feature_tol(&self) -> f64 {
        WITNESS_FEATURE * self.tol
    }

    /// Radius within which a point lies on a vertex or an edge when choosing the faces to scan
    /// (see [`FEATURE_CLASSIFICATION`]).
    #[inline]
    pub(crate) fn feature_tol(&self) -> f64 {
        FEATURE_CLASSIFICATION * self.tol
    }

    /// Rotates a direction of B's frame into A's frame.
    #[inline]
    pub(crate) fn dir_to_a(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.b_to_a.rotation * v
    }

    /// Rotates a direction of A's frame into B's frame.
    #[inline]
    pub(crate) fn dir_to_b(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.a_to_b.rotation * v
    }

    /// Plane of B's face `g`, expressed in A's frame.
    #[inline]
    pub(crate) fn plane_b_in_a(&self, g: FaceId) -> Plane {
        let pl = self.b.plane(g);
        let normal = self.b_to_a.rotation * pl.normal;
        Plane { normal, offset: pl.offset + normal.dot(&self.b_to_a.translation.vector) }
    }

    /// Exact distance between face `f` of A and face `g` of B, in A's frame.
    pub(crate) fn face_distance(&mut self, f: FaceId, g: FaceId, stats: &mut QueryStats) -> PolygonDistance {
        stats.polygon_distances += 1;
        let a = self.a;
        let plane_b = self.plane_b_in_a(g);
        let pts_b = self.face_b_in_a(g);
        polygon_distance(a.face_points(f), a.plane(f), pts_b, &plane_b)
    }

    /// The vertices of B's face `g` in A's frame, in the frame's scratch buffer.
    #[inline]
    fn face_b_in_a(&mut self, g: FaceId) -> &[Point3<f64>] {
        let pts_b = self.b.face_points(g);
        let n = pts_b.len();
        let iso = self.b_to_a;
        let buf: &mut [Point3<f64>] = if n <= SMALL_FACE {
            &mut self.small[..n]
        } else {
            self.large.clear();
            self.large.resize(n, Point3::origin());
            &mut self.large[..]
        };
        for (dst, src) in buf.iter_mut().zip(pts_b) {
            *dst = iso * src;
        }
        buf
    }

    /// Reciprocal visibility of faces `f` (of A) and `g` (of B) given their nearest pair `pd`:
    /// `n_A · (b - a) >= 0` and `n_B · (a - b) >= 0`, to rounding. Faces of point and segment
    /// bodies have a zero normal and count as visible from everywhere.
    #[inline]
    pub(crate) fn reciprocally_visible(&self, f: FaceId, g: FaceId, pd: &PolygonDistance) -> bool {
        let d = pd.point_b - pd.point_a;
        let na = self.a.plane(f).normal;
        let nb = self.b_to_a.rotation * self.b.plane(g).normal;
        na.dot(&d) >= -self.tol && nb.dot(&d) <= self.tol
    }

    /// Transforms a point of A's frame into B's frame.
    #[inline]
    pub(crate) fn to_b(&self, p: &Point3<f64>) -> Point3<f64> {
        self.a_to_b * p
    }

    /// Transforms a point of B's frame into A's frame.
    #[inline]
    pub(crate) fn to_a(&self, p: &Point3<f64>) -> Point3<f64> {
        self.b_to_a * p
    }
}

/// The lowest-dimensional feature of face `f` of `body` (local frame) within `tol` of `p`:
/// a vertex, an edge, or the face itself.
pub(crate) fn classify_on_face(body: &ConvexPolyhedron, f: FaceId, p: &Point3<f64>, tol: f64) -> Feature {
    let ids = body.face(f);
    let pts = body.face_points(f);
    let tol_sq = tol * tol;
    // Nearest vertex, then nearest edge: on sliver faces a point can be within `tol` of two
    // edges, and the first one found need not be the one it lies on.
    let mut best: Option<(f64, Feature)> = None;
    for (i, q) in pts.iter().enumerate() {
        let d = (p - q).norm_squared();
        if d <= tol_sq && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, Feature::Vertex(ids[i])));
        }
    }
    if let Some((_, feature)) = best {
        return feature;
    }
    if pts.len() >= 2 {
        let m = if pts.len() == 2 { 1 } else { pts.len() };
        for i in 0..m {
            let j = (i + 1) % pts.len();
            let (_, _, d) = point_segment(p, &pts[i], &pts[j]);
            if d <= tol_sq && best.is_none_or(|(bd, _)| d < bd) {
                let (u, v) = (ids[i], ids[j]);
                best = Some((d, Feature::Edge(u.min(v), u.max(v))));
            }
        }
    }
    best.map_or(Feature::Face(f), |(_, feature)| feature)
}

/// Faces of `body` that contain `feature` (a feature of face `f`), `f` included: all faces at a
/// vertex, the two faces of an edge, or the face alone. No allocation.
pub(crate) fn faces_of_feature_iter<'b>(body: &'b ConvexPolyhedron, f: FaceId, feature: Feature) -> FeatureFaces<'b> {
    match feature {
        Feature::Vertex(v) => FeatureFaces::Slice(body.vertex_faces(v).iter()),
        Feature::Edge(u, v) => {
            // The face across the edge from f; for non-solids the opposite table points to the
            // other copy (polygon) or to f itself (segment).
            let ids = body.face(f);
            let opp = body.face_edge_opposites(f);
            let mut other = f;
            for i in 0..ids.len() {
                let j = (i + 1) % ids.len();
                if (ids[i] == u && ids[j] == v) || (ids[i] == v && ids[j] == u) {
                    other = opp[i];
                    break;
                }
            }
            FeatureFaces::Two([f, other], 0)
        }
        // A flat body's two faces are copies of one polygon: every point of one lies on the other.
        Feature::Face(_) if body.kind() == BodyKind::Polygon => FeatureFaces::Two([0, 1], 0),
        Feature::Face(g) => FeatureFaces::Two([g, g], 1),
    }
}

/// Iterator over the faces containing a feature.
pub(crate) enum FeatureFaces<'b> {
    Slice(std::slice::Iter<'b, FaceId>),
    Two([FaceId; 2], usize),
}

impl Iterator for FeatureFaces<'_> {
    type Item = FaceId;
    #[inline]
    fn next(&mut self) -> Option<FaceId> {
        match self {
            FeatureFaces::Slice(it) => it.next().copied(),
            FeatureFaces::Two(ids, i) => {
                if *i < 2 {
                    let r = ids[*i];
                    *i += 1;
                    Some(r)
                } else {
                    None
                }
            }
        }
    }
}

/// Nearest point of face `f` of `body` to `p` (local frame) and the squared distance.
#[inline]
pub(crate) fn closest_on_face(body: &ConvexPolyhedron, f: FaceId, p: &Point3<f64>) -> (Point3<f64>, f64) {
    closest_point_on_polygon(p, body.face_points(f), body.plane(f))
}

/// Unit vector or zero.
#[inline]
pub(crate) fn normalize_or_zero(v: &Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 0.0 && n.is_finite() {
        v / n
    } else {
        Vector3::zeros()
    }
}

impl PairFrame<'_> {
    /// Result with distance 0 at the common point `p` (A frame); `normal` (A frame) may be zero.
    // Every field of the result but the distance: a struct for them would be the result itself.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn contact_result(
        &self,
        status: ContactStatus,
        p: &Point3<f64>,
        normal: &Vector3<f64>,
        fa: FaceId,
        fb: FaceId,
        exit: Exit,
        stats: QueryStats,
    ) -> DistanceResult {
        self.contact_result_with(status, p, normal, (fa, fb), exit, stats, None)
    }

    /// [`Self::contact_result`] with the penetration already computed (when the status decision
    /// needed it), so it is not computed twice.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn contact_result_with(
        &self,
        status: ContactStatus,
        p: &Point3<f64>,
        normal: &Vector3<f64>,
        (fa, fb): (FaceId, FaceId),
        exit: Exit,
        mut stats: QueryStats,
        known: Option<Penetration>,
    ) -> DistanceResult {
        let feature_a = classify_on_face(self.a, fa, p, self.feature_tol());
        let feature_b = classify_on_face(self.b, fb, &self.to_b(p), self.feature_tol());
        // The interiors intersect: the result is the penetration (signed distance -depth, the
        // deepest points, the push-out normal), computed with its certificate. Otherwise one
        // common point and the given normal.
        let pen = status.penetrates().then(|| known.unwrap_or_else(|| penetration(self, self.depth_seed, &mut stats)));
        let (signed_distance, pa, pb, n) = match &pen {
            Some(pen) => (-pen.bounds.upper, pen.point_a, pen.point_b, pen.normal),
            None => (0.0, *p, *p, *normal),
        };
        DistanceResult {
            distance: 0.0,
            signed_distance,
            point_a: self.pose_a * pa,
            point_b: self.pose_a * pb,
            normal: self.pose_a.rotation * n,
            status,
            exit,
            face_a: fa,
            face_b: fb,
            feature_a,
            feature_b,
            depth: pen.map(|pen| pen.bounds),
            depth_seed: pen.map(|pen| pen.seed),
            stats,
        }
    }

    /// Result for witness points `pa` on face `fa` and `pb` on face `fb` (A frame). The normal is
    /// `normal` when given (a separating-plane normal found for touching bodies), else the
    /// witness direction refined with the witness features (see [`Self::refined_normal`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn pair_result(
        &mut self,
        status: ContactStatus,
        pa: &Point3<f64>,
        pb: &Point3<f64>,
        normal: Option<Vector3<f64>>,
        fa: FaceId,
        fb: FaceId,
        exit: Exit,
        stats: QueryStats,
    ) -> DistanceResult {
        let feature_a = classify_on_face(self.a, fa, pa, self.witness_feature_tol());
        let feature_b = classify_on_face(self.b, fb, &self.to_b(pb), self.witness_feature_tol());
        self.pair_result_with_features(status, pa, pb, normal, (fa, feature_a), (fb, feature_b), exit, stats)
    }

    /// [`Self::pair_result`] with the witness features already classified
    /// ([`Self::witness_feature_tol`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn pair_result_with_features(
        &mut self,
        status: ContactStatus,
        pa: &Point3<f64>,
        pb: &Point3<f64>,
        normal: Option<Vector3<f64>>,
        (fa, feature_a): (FaceId, Feature),
        (fb, feature_b): (FaceId, Feature),
        exit: Exit,
        stats: QueryStats,
    ) -> DistanceResult {
        if let Some(n) = normal {
            return self.assemble(status, pa, pb, n, (fa, feature_a), (fb, feature_b), exit, stats);
        }
        let (mut pa, mut pb, mut fa, mut fb, mut feature_a, mut feature_b) = (*pa, *pb, fa, fb, feature_a, feature_b);
        let mut normal = self.refined_normal(&(pb - pa), feature_a, feature_b);
        // Near contact the witness direction is only known to (point rounding) / distance; the
        // refined normal is checked by its slab (two support queries) and, if it falls short,
        // the feature normals are searched for one that proves the distance and that `b - a`
        // follows (see `best_slab_normal`). Far away, the witness direction is exact enough.
        //
        // When none does, the pair is a near-tie that only looked optimal to rounding (two
        // feature pairs equally near, or faces reciprocally visible within the tolerance while a
        // sliver face tilts away): the nearest pair then lies on the faces at the vertices
        // supporting the bodies along the best normal found, and the search starts again there.
        // Each move strictly shortens the distance; at most `MAX_POLISH` moves.
        for _ in 0..=MAX_POLISH {
            let dist = (pb - pa).norm();
            let tilt = self.tol / dist;
            if tilt <= 1e-12 {
                break;
            }
            let mut scratch = QueryStats::default();
            // Candidates within `max_tilt` (chord) of the witness direction. A slab along an axis
            // tilted by `θ` from the true normal loses `d (1 - cos θ)` by the tilt alone, so at a gap
            // of a few tolerances (chord `4 sqrt(tol / d)`: the loss is then `8 tol`) any feature
            // direction may be the one that proves the distance.
            let max_tilt = (1e3 * tilt).min(0.1).max(4.0 * tilt.sqrt()).min(2.0);
            let best = super::contact::best_slab_normal(self, &pa, fa, &pb, fb, &normal, max_tilt, &mut scratch);
            normal = best.axis;
            if best.reached || status != ContactStatus::Separated {
                break;
            }
            let Some((pd, f, g)) = self.nearest_faces_at(best.support_a, best.support_b) else { break };
            let d = pd.dist_sq.sqrt();
            if pd.intersecting || d >= dist || d <= self.touching_tol() {
                break;
            }
            (pa, pb, fa, fb) = (pd.point_a, pd.point_b, f, g);
            feature_a = classify_on_face(self.a, f, &pa, self.witness_feature_tol());
            feature_b = classify_on_face(self.b, g, &self.to_b(&pb), self.witness_feature_tol());
            normal = self.refined_normal(&(pb - pa), feature_a, feature_b);
        }
        self.assemble(status, &pa, &pb, normal, (fa, feature_a), (fb, feature_b), exit, stats)
    }

    /// The nearest pair among the faces of A at vertex `va` and the faces of B at vertex `vb`
    /// (A frame), with the faces. Each face of B is transformed once, into the frame's scratch
    /// buffer.
    fn nearest_faces_at(&mut self, va: VertexId, vb: VertexId) -> Option<(PolygonDistance, FaceId, FaceId)> {
        let (a, b) = (self.a, self.b);
        let mut best: Option<(PolygonDistance, FaceId, FaceId)> = None;
        for &g in b.vertex_faces(vb) {
            let plane_b = self.plane_b_in_a(g);
            let pts_b = self.face_b_in_a(g);
            for &f in a.vertex_faces(va) {
                let pd = polygon_distance(a.face_points(f), a.plane(f), pts_b, &plane_b);
                if best.as_ref().is_none_or(|(b, _, _)| pd.dist_sq < b.dist_sq) {
                    best = Some((pd, f, g));
                }
            }
        }
        best
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        &self,
        status: ContactStatus,
        pa: &Point3<f64>,
        pb: &Point3<f64>,
        normal: Vector3<f64>,
        (fa, feature_a): (FaceId, Feature),
        (fb, feature_b): (FaceId, Feature),
        exit: Exit,
        stats: QueryStats,
    ) -> DistanceResult {
        let distance = (pb - pa).norm();
        DistanceResult {
            distance,
            signed_distance: distance,
            point_a: self.pose_a * pa,
            point_b: self.pose_a * pb,
            normal: self.pose_a.rotation * normal,
            status,
            exit,
            face_a: fa,
            face_b: fb,
            feature_a,
            feature_b,
            depth: None,
            depth_seed: None,
            stats,
        }
    }

    /// Unit normal from A to B (A frame) for witness difference `d = b - a`.
    ///
    /// `d / |d|` carries the witness points' rounding divided by the distance, which at small
    /// distances tilts the normal enough to spoil a separating-slab certificate (an error of
    /// 1e-16 in the points tilts a normal of a 1e-6 gap by 1e-10). The witness features pin the
    /// exact normal down: a face interior gives its plane normal, two edges their cross product,
    /// one edge a direction perpendicular to it. The refined normal is used only when it lies
    /// within the rounding uncertainty of `d / |d|` (a few ulps of the coordinates over the
    /// distance): a witness feature misread on a sliver face must not tilt the normal.
    pub(crate) fn refined_normal(&self, d: &Vector3<f64>, feature_a: Feature, feature_b: Feature) -> Vector3<f64> {
        let u0 = normalize_or_zero(d);
        if u0 == Vector3::zeros() {
            return u0;
        }
        let uncertainty = (self.tol / 16.0 / d.norm()).min(0.05);
        let agree = |u: Vector3<f64>| (u - u0).norm() <= uncertainty;
        let rot = self.b_to_a.rotation;
        if let Feature::Face(f) = feature_a {
            let n = self.a.plane(f).normal;
            if agree(n) {
                return n;
            }
        }
        if let Feature::Face(g) = feature_b {
            let n = -(rot * self.b.plane(g).normal);
            if agree(n) {
                return n;
            }
        }
        let edge_a = match feature_a {
            Feature::Edge(u, v) => Some(normalize_or_zero(&(self.a.vertex(v) - self.a.vertex(u)))),
            _ => None,
        };
        let edge_b = match feature_b {
            Feature::Edge(u, v) => Some(normalize_or_zero(&(rot * (self.b.vertex(v) - self.b.vertex(u))))),
            _ => None,
        };
        if let (Some(ea), Some(eb)) = (edge_a, edge_b) {
            let c = ea.cross(&eb);
            if c.norm() > 1e-3 {
                let c = c.normalize();
                let c = if c.dot(&u0) < 0.0 { -c } else { c };
                if agree(c) {
                    return c;
                }
            }
        }
        let mut u = u0;
        for e in [edge_a, edge_b].into_iter().flatten() {
            u -= e * u.dot(&e);
        }
        let u = normalize_or_zero(&u);
        if agree(u) {
            u
        } else {
            u0
        }
    }
}
