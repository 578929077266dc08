//! QLDPA, the quasilocal descent-projection algorithm (Llanas, Fernández de Sevilla, Feliú).
//!
//! Steps (see `docs/qldpa.md` for the reconstruction and the proofs we rely on):
//! - **I, start**: the paper's strategy of Section 4.1 (centroids instead of bounding-box centres,
//!   which the paper allows and which always lie inside), or a warm-start face pair.
//! - **II/III, descent** from a reciprocally visible (RV) pair `(A, B)` with nearest pair `(a, b)`:
//!   scan neighbour faces of `B` against `A` and of `A` against `B`. By Lemma 4 of the paper only
//!   faces that contain `b` (resp. `a`) can improve, so with pruning on we scan just those: none when
//!   the witness point is inside its face. The best improving RV pair is a visible descent.
//! - **IV, decision**: no improving neighbour and `(A, B)` RV: Theorem 1 (the sufficient condition
//!   of global minimum) says `(A, B)` is a nearest face pair. Improving pairs that are all non-RV
//!   make `(A, B)` a WVD pair: move to the best of them and project (V).
//! - **V, projection** (one swap-algorithm step): `bp = π_B(a)`, `ap = π_A(bp)`; an RV pair among the
//!   faces containing `ap` and `bp` returns to II; `|a - ap| < EPS` ends with the swap criterion;
//!   otherwise `a <- t a + (1 - t) ap` and repeat.
//!
//! Every loop is bounded; the result names the exit that ended it.
//!
//! Formula (3) (distance = least face-pair distance) fails when one body contains the other; a
//! positive face-pair minimum is therefore followed by a containment test, and every common point
//! found on the way is classified exactly (see `contact.rs`).

use nalgebra::{Isometry3, Point3, Vector3};

use super::contact::{classify_common_point, CommonPointVerdict};
use super::pair::{classify_on_face, faces_of_feature_iter, PairFrame};
use super::polygon::PolygonDistance;
use super::polyhedron::{BodyKind, ConvexPolyhedron, FaceId, Feature};
use super::projection::{contains_point, project_point, Projection};
use super::result::{ContactStatus, DistanceResult, Exit, QueryParams, QueryStats, WarmStart};

/// Exact distance between `a` placed at `pose_a` and `b` placed at `pose_b` (local to world) by
/// QLDPA. `warm` starts the descent from a previous result's faces.
pub fn qldpa_distance(
    a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
    params: &QueryParams,
    warm: Option<WarmStart>,
) -> DistanceResult {
    let mut q = Qldpa {
        frame: PairFrame::new(a, pose_a, b, pose_b).with_depth_seed(warm.and_then(|w| w.depth_seed)),
        params,
        stats: QueryStats::default(),
    };
    q.run(warm)
}

/// A face pair with its nearest pair of points (A frame).
#[derive(Clone, Copy, Debug)]
struct FacePair {
    fa: FaceId,
    fb: FaceId,
    pd: PolygonDistance,
}

// `Done` holds the result by value (about 1 KB with its depth seed); it is moved once per query.
#[allow(clippy::large_enum_variant)]
enum Next {
    Descend(FacePair),
    Project(FacePair),
    Done(DistanceResult),
}

struct Qldpa<'a, 'p> {
    frame: PairFrame<'a>,
    params: &'p QueryParams,
    stats: QueryStats,
}

impl Qldpa<'_, '_> {
    fn run(&mut self, warm: Option<WarmStart>) -> DistanceResult {
        let mut next = match warm.filter(|w| {
            (w.face_a as usize) < self.frame.a().num_faces() && (w.face_b as usize) < self.frame.b().num_faces()
        }) {
            Some(w) => self.enter(w.face_a, w.face_b),
            None => self.start(),
        };
        let mut descents = 0u32;
        loop {
            next = match next {
                Next::Done(r) => return r,
                Next::Descend(pair) => {
                    descents += 1;
                    if descents > self.params.max_descent_steps {
                        return self.finish_separated(&pair, Exit::IterationLimit);
                    }
                    self.descend(pair)
                }
                Next::Project(pair) => self.project(pair),
            }
        }
    }

    /// Step I with the paper's start strategy (Section 4.1).
    fn start(&mut self) -> Next {
        let (a, b) = (self.frame.a(), self.frame.b());
        let cp = *a.centroid();
        let cq = self.frame.to_a(b.centroid());
        let s = cq - cp;
        if s == Vector3::zeros() {
            // The centroids are common points (each lies in its body).
            return Next::Done(self.common_point(&cp, 0, 0, false, Exit::CommonPoint));
        }
        // v0: vertex of B minimising v · s (hill climbing in B's frame).
        let s_b = self.frame.dir_to_b(&s);
        let (v0, steps) = b.support_vertex(&(-s_b));
        self.stats.walk_steps += steps as u32;
        let v0_a = self.frame.to_a(b.vertex(v0));
        let proj = self.project_a(&v0_a, None);
        if proj.inside {
            // v0 may lie a hair inside A and the bodies still touch to rounding (the exit face of
            // the containment walk is not the nearest face, so its height proves nothing): the
            // separating-axis search decides.
            let fb = b.vertex_faces(v0)[0];
            return Next::Done(self.common_point(&v0_a, proj.face, fb, true, Exit::CommonPoint));
        }
        let r = proj.point - v0_a;
        // A0: a face containing p with r · n <= 0, i.e. facing v0 (the most facing one).
        let fa = most_facing(a, faces_of_feature_iter(a, proj.face, proj.feature), &(-r)).unwrap_or(proj.face);
        // B0: a face containing v0, preferably with r · n_B >= 0 (the most facing one).
        let r_b = self.frame.dir_to_b(&r);
        let fb0 = most_facing(b, b.vertex_faces(v0).iter().copied(), &r_b).unwrap_or(b.vertex_faces(v0)[0]);
        if !self.params.polish_start {
            return self.enter(fa, fb0);
        }
        // Polished start (not in the paper): one full swap iteration, q = π_B(p), p2 = π_A(q),
        // started from the faces just chosen (q is usually next to v0). The faces containing p2
        // and q are usually the nearest pair already, so the slab proof can close the query with
        // a single polygon distance instead of a descent over vertex neighbourhoods.
        let q = self.project_b(&proj.point, Some(fb0));
        if q.inside {
            return Next::Done(self.common_point(&proj.point, fa, q.face, true, Exit::CommonPoint));
        }
        let q_a = self.frame.to_a(&q.point);
        let p2 = self.project_a(&q_a, Some(fa));
        if p2.inside {
            return Next::Done(self.common_point(&q_a, p2.face, q.face, true, Exit::CommonPoint));
        }
        let dq = q_a - p2.point;
        let dq_b = self.frame.dir_to_b(&dq);
        let fb = most_facing(b, faces_of_feature_iter(b, q.face, q.feature), &(-dq_b)).unwrap_or(q.face);
        let fa = most_facing(a, faces_of_feature_iter(a, p2.face, p2.feature), &dq).unwrap_or(p2.face);
        self.enter(fa, fb)
    }

    /// Evaluates a face pair and decides where to go: contact, descent (RV) or projection (non-RV).
    fn enter(&mut self, fa: FaceId, fb: FaceId) -> Next {
        let pd = self.frame.face_distance(fa, fb, &mut self.stats);
        let pair = FacePair { fa, fb, pd };
        if pd.intersecting {
            return Next::Done(self.common_point(&pd.point_a, fa, fb, true, Exit::CommonPoint));
        }
        if self.frame.reciprocally_visible(fa, fb, &pd) {
            // The descent tries the slab proof first.
            return Next::Descend(pair);
        }
        if let Some(proof) = self.slab_proof(&pair) {
            return Next::Done(self.finish_proven(&pair, proof));
        }
        Next::Project(pair)
    }

    /// A local proof that `pair`'s witness points are a nearest pair of the bodies, without
    /// evaluating any other face pair (not in the paper).
    ///
    /// With `u` the unit normal from a to b, the slab `min_B u·y - max_A u·x` is a lower bound on
    /// the distance, and it equals `|b - a|` exactly when the witness feature of A is a support
    /// feature of A in direction `u` and B's witness feature one of B in `-u`. On a convex
    /// polytope a vertex is a support vertex iff none of its edge neighbours is higher, so the
    /// check only reads the neighbours of the witness features' vertices (a face needs none when
    /// `u` is its own normal). The normal comes from the features where they pin it down (face
    /// normal, edge cross product); a witness direction tilted by rounding simply fails the check
    /// and the descent goes on as in the paper. Returns the proven normal (A frame).
    fn slab_proof(&mut self, pair: &FacePair) -> Option<(Vector3<f64>, Feature, Feature)> {
        if !self.params.slab_proof {
            return None;
        }
        let (a, b) = (self.frame.a(), self.frame.b());
        let pd = &pair.pd;
        let d = pd.point_b - pd.point_a;
        if d.norm() <= self.frame.touching_tol() {
            return None;
        }
        let tol = self.frame.tol();
        let b_local = self.frame.to_b(&pd.point_b);
        let feat_a = classify_on_face(a, pair.fa, &pd.point_a, self.frame.witness_feature_tol());
        let feat_b = classify_on_face(b, pair.fb, &b_local, self.frame.witness_feature_tol());
        let u = self.frame.refined_normal(&d, feat_a, feat_b);
        if !a.feature_supports(feat_a, &u, &pd.point_a, tol) {
            return None;
        }
        let u_b = self.frame.dir_to_b(&(-u));
        if !b.feature_supports(feat_b, &u_b, &b_local, tol) {
            return None;
        }
        Some((u, feat_a, feat_b))
    }

    /// Result for a pair proven optimal by [`Self::slab_proof`].
    fn finish_proven(
        &mut self,
        pair: &FacePair,
        (normal, feat_a, feat_b): (Vector3<f64>, Feature, Feature),
    ) -> DistanceResult {
        let pd = &pair.pd;
        self.frame.pair_result_with_features(
            ContactStatus::Separated,
            &pd.point_a,
            &pd.point_b,
            Some(normal),
            (pair.fa, feat_a),
            (pair.fb, feat_b),
            Exit::GlobalMinimum,
            self.stats,
        )
    }

    /// Steps II–IV from an RV pair.
    fn descend(&mut self, cur: FacePair) -> Next {
        if let Some(proof) = self.slab_proof(&cur) {
            return Next::Done(self.finish_proven(&cur, proof));
        }
        let mut best_rv: Option<FacePair> = None;
        let mut best_non_rv: Option<FacePair> = None;

        // II: neighbours of B (containing b) against A; III: neighbours of A (containing a)
        // against B.
        for side in [Side::B, Side::A] {
            if let Some(done) = self.scan_neighbours(&cur, side, &mut best_rv, &mut best_non_rv) {
                return done;
            }
        }

        // IV.
        if let Some(p) = best_rv {
            self.stats.descent_steps += 1;
            return Next::Descend(p);
        }
        if let Some(p) = best_non_rv {
            // (A, B) is a WVD pair: invisible descent, then projection.
            self.stats.descent_steps += 1;
            return Next::Project(p);
        }
        Next::Done(self.finish_separated(&cur, Exit::GlobalMinimum))
    }

    /// Steps II (`Side::B`: faces of B next to the current one, against A's face) and III
    /// (`Side::A`). Returns the query's end when a candidate pair intersects.
    fn scan_neighbours(
        &mut self,
        cur: &FacePair,
        side: Side,
        best_rv: &mut Option<FacePair>,
        best_non_rv: &mut Option<FacePair>,
    ) -> Option<Next> {
        let (body, own, witness) = match side {
            Side::A => (self.frame.a(), cur.fa, cur.pd.point_a),
            Side::B => (self.frame.b(), cur.fb, self.frame.to_b(&cur.pd.point_b)),
        };
        let candidates = if self.params.prune_neighbors {
            let feature = classify_on_face(body, own, &witness, self.frame.feature_tol());
            CandidateFaces::Feature(faces_of_feature_iter(body, own, feature))
        } else {
            CandidateFaces::All(body.face_neighbors(own).iter())
        };
        for g in candidates {
            if g == own {
                continue;
            }
            let (fa, fb) = match side {
                Side::A => (g, cur.fb),
                Side::B => (cur.fa, g),
            };
            let pd = self.frame.face_distance(fa, fb, &mut self.stats);
            if pd.intersecting {
                return Some(Next::Done(self.common_point(&pd.point_a, fa, fb, true, Exit::CommonPoint)));
            }
            self.consider(FacePair { fa, fb, pd }, cur.pd.dist_sq, best_rv, best_non_rv);
        }
        None
    }

    /// Keeps `cand` if it improves on the current distance by more than rounding. Moves that gain
    /// less than the pair tolerance are noise: taking them could cycle between a WVD pair and the
    /// RV pair its projection leads back to, and refusing them costs at most that tolerance.
    fn consider(
        &self,
        cand: FacePair,
        d_cur_sq: f64,
        best_rv: &mut Option<FacePair>,
        best_non_rv: &mut Option<FacePair>,
    ) {
        let d_cur = d_cur_sq.sqrt();
        if d_cur <= self.frame.tol() || cand.pd.dist_sq.sqrt() >= d_cur - self.frame.tol() {
            return;
        }
        let slot = if self.frame.reciprocally_visible(cand.fa, cand.fb, &cand.pd) { best_rv } else { best_non_rv };
        if slot.is_none_or(|s| cand.pd.dist_sq < s.pd.dist_sq) {
            *slot = Some(cand);
        }
    }

    /// Step V: swap-algorithm steps from the point `a` of `pair` until an RV face pair appears.
    fn project(&mut self, pair: FacePair) -> Next {
        let (a_body, b_body) = (self.frame.a(), self.frame.b());
        let mut x = pair.pd.point_a;
        let mut start_a = pair.fa;
        let mut start_b = pair.fb;
        let mut best = pair;
        for _ in 0..self.params.max_swap_iterations {
            self.stats.swap_iterations += 1;
            let bp = self.project_b(&x, Some(start_b));
            if bp.inside {
                // x, a point of A's boundary (exactly so when t = 0), lies in B.
                return Next::Done(self.common_point(&x, start_a, bp.face, true, Exit::CommonPoint));
            }
            let bp_a = self.frame.to_a(&bp.point);
            let ap = self.project_a(&bp_a, Some(start_a));
            if ap.inside {
                // bp, a point of B's boundary, lies in A.
                return Next::Done(self.common_point(&bp_a, ap.face, bp.face, true, Exit::CommonPoint));
            }
            start_a = ap.face;
            start_b = bp.face;
            // Look for an RV pair among FP(ap) × FQ(bp).
            let mut rv: Option<FacePair> = None;
            for f in faces_of_feature_iter(a_body, ap.face, ap.feature) {
                for g in faces_of_feature_iter(b_body, bp.face, bp.feature) {
                    let pd = self.frame.face_distance(f, g, &mut self.stats);
                    if pd.intersecting {
                        return Next::Done(self.common_point(&pd.point_a, f, g, true, Exit::CommonPoint));
                    }
                    let cand = FacePair { fa: f, fb: g, pd };
                    if pd.dist_sq < best.pd.dist_sq {
                        best = cand;
                    }
                    if self.frame.reciprocally_visible(f, g, &pd) && rv.is_none_or(|r| pd.dist_sq < r.pd.dist_sq) {
                        rv = Some(cand);
                    }
                }
            }
            if let Some(p) = rv {
                return Next::Descend(p);
            }
            let step = (x - ap.point).norm();
            if step < self.params.eps.max(self.frame.tol()) {
                return Next::Done(self.finish_separated(&best, Exit::SwapConverged));
            }
            let t = self.params.t;
            x = Point3::from(x.coords * t + ap.point.coords * (1.0 - t));
        }
        Next::Done(self.finish_separated(&best, Exit::IterationLimit))
    }

    fn project_a(&mut self, x_a: &Point3<f64>, start: Option<FaceId>) -> Projection {
        self.stats.projections += 1;
        let p = project_point(self.frame.a(), x_a, start, self.frame.tol(), self.frame.feature_tol());
        self.stats.walk_steps += p.steps;
        p
    }

    /// Projects a point of A's frame onto B; the result is in B's frame.
    fn project_b(&mut self, x_a: &Point3<f64>, start: Option<FaceId>) -> Projection {
        self.stats.projections += 1;
        let x_b = self.frame.to_b(x_a);
        let p = project_point(self.frame.b(), &x_b, start, self.frame.tol(), self.frame.feature_tol());
        self.stats.walk_steps += p.steps;
        p
    }

    /// Result for a common point `p` (A frame).
    fn common_point(
        &mut self,
        p: &Point3<f64>,
        fa: FaceId,
        fb: FaceId,
        on_boundary: bool,
        exit: Exit,
    ) -> DistanceResult {
        let verdict = classify_common_point(&self.frame, p, fa, fb, on_boundary, &mut self.stats);
        self.common_point_result(verdict, fa, fb, exit)
    }

    /// Result for a classified common point (faces `fa`, `fb`).
    fn common_point_result(
        &mut self,
        verdict: CommonPointVerdict,
        fa: FaceId,
        fb: FaceId,
        exit: Exit,
    ) -> DistanceResult {
        let exit = if matches!(verdict.status, ContactStatus::ContainedAInB | ContactStatus::ContainedBInA) {
            Exit::Containment
        } else {
            exit
        };
        let (point, normal) = (verdict.point, verdict.normal);
        self.frame.contact_result_with(verdict.status, &point, &normal, (fa, fb), exit, self.stats, verdict.penetration)
    }

    /// Result for a face pair at positive distance: containment test, then the separated (or, at
    /// rounding-level distance, touching) result.
    fn finish_separated(&mut self, pair: &FacePair, exit: Exit) -> DistanceResult {
        let (a, b) = (self.frame.a(), self.frame.b());
        let pd = &pair.pd;
        let distance = pd.dist_sq.sqrt();
        let touching = distance <= self.frame.touching_tol();
        let mut normal_a = None;
        let mut status = ContactStatus::Separated;
        if touching {
            let verdict = classify_common_point(&self.frame, &pd.point_a, pair.fa, pair.fb, true, &mut self.stats);
            match verdict.status {
                ContactStatus::Touching => {
                    status = ContactStatus::Touching;
                    normal_a = Some(verdict.normal);
                }
                // Classified already (with its penetration): not classified again.
                _ => return self.common_point_result(verdict, pair.fa, pair.fb, exit),
            }
        }
        // Containment. At a global-minimum exit the pair is RV with D > 0, which excludes it:
        // n_A · (b - a) >= 0 puts b outside A's face plane (or on it but off the face), so b is not
        // in A and B is not inside A; symmetrically for A. Other exits test the witness points
        // (with boundaries apart, one body is inside the other iff any of its points is), each
        // from the face next to it so the hill climb is short.
        if exit != Exit::GlobalMinimum && status == ContactStatus::Separated {
            let (b_in_a, _, s1) = contains_point(a, &pd.point_b, Some(pair.fa), self.frame.tol());
            self.stats.walk_steps += s1;
            if b_in_a && a.kind() == BodyKind::Solid {
                return self.common_point(&pd.point_b, pair.fa, pair.fb, false, Exit::Containment);
            }
            let (a_in_b, _, s2) = contains_point(b, &self.frame.to_b(&pd.point_a), Some(pair.fb), self.frame.tol());
            self.stats.walk_steps += s2;
            if a_in_b && b.kind() == BodyKind::Solid {
                return self.common_point(&pd.point_a, pair.fa, pair.fb, false, Exit::Containment);
            }
        }
        self.frame.pair_result(status, &pd.point_a, &pd.point_b, normal_a, pair.fa, pair.fb, exit, self.stats)
    }
}

/// The face among `faces` whose outward normal points most along `dir` (body's frame).
fn most_facing(body: &ConvexPolyhedron, faces: impl Iterator<Item = FaceId>, dir: &Vector3<f64>) -> Option<FaceId> {
    faces.map(|f| (dir.dot(&body.plane(f).normal), f)).max_by(|x, y| x.0.total_cmp(&y.0)).map(|(_, f)| f)
}

/// Which body's neighbour faces a scan walks.
#[derive(Clone, Copy)]
enum Side {
    A,
    B,
}

/// Faces to scan in steps II/III: those containing the witness feature (pruned) or all of N(F).
enum CandidateFaces<'b> {
    Feature(super::pair::FeatureFaces<'b>),
    All(std::slice::Iter<'b, FaceId>),
}

impl Iterator for CandidateFaces<'_> {
    type Item = FaceId;
    #[inline]
    fn next(&mut self) -> Option<FaceId> {
        match self {
            CandidateFaces::Feature(it) => it.next(),
            CandidateFaces::All(it) => it.next().copied(),
        }
    }
}
