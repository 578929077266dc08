//! Stage 5 for solids: Quickhull with every visibility decision made by the exact `orient3d`
//! predicate, so the triangulation is always a consistent convex surface.

use robust::orient3d;

use super::error::HullError;
use super::vec3::{add, coord3, cross, dot, norm, scale, sub, V3};
use super::NONE;

/// A point is dropped from Quickhull when it provably lies within this many tolerances of the
/// current hull (height plus float error bound, over a face it projects into). Points near a face
/// plane within the tolerance plus rounding noise then never become vertices, which is what makes
/// nearly coplanar faces merge cleanly.
const DROP_SLACK: f64 = 2.0;

/// A triangle of the Quickhull surface, counter-clockwise seen from outside.
#[derive(Clone, Copy)]
struct Face {
    v: [u32; 3],
    /// `adj[i]`: the face across the edge `v[i] -> v[(i + 1) % 3]`.
    adj: [u32; 3],
    /// Float unit normal (zero if it could not be computed): only used to *choose* points and
    /// to drop points provably near the hull, never for a visibility decision.
    normal: V3,
    /// Bound on the height error per unit distance from `v[0]` (infinite if no normal).
    err_k: f64,
    /// Head of the outside-set list (points strictly above this face).
    head: u32,
    furthest: u32,
    furthest_h: f64,
    /// Visit stamp and visibility of the current step's search.
    visit: u32,
    visible: bool,
    alive: bool,
}

/// The triangulated hull surface: triangles with neighbour indices.
pub(super) struct TriMesh {
    pub(super) tris: Vec<[u32; 3]>,
    pub(super) adj: Vec<[u32; 3]>,
}

/// Quickhull state. Outside sets are intrusive linked lists over the points (`next`), dead
/// faces are recycled through `free`: memory stays O(n).
pub(super) struct QuickHull<'a> {
    pts: &'a [V3],
    tol: f64,
    faces: Vec<Face>,
    free: Vec<u32>,
    next: Vec<u32>,
    stamp: u32,
    visible: Vec<u32>,
    horizon: Vec<(u32, u32, u32)>,
    new_faces: Vec<u32>,
    start_of: Vec<u32>,
    start_stamp: Vec<u32>,
    stack: Vec<u32>,
}

impl<'a> QuickHull<'a> {
    pub(super) fn new(pts: &'a [V3], tol: f64) -> Self {
        let n = pts.len();
        QuickHull {
            pts,
            tol,
            faces: Vec::with_capacity(2 * n.min(1 << 20) + 8),
            free: Vec::new(),
            next: vec![NONE; n],
            stamp: 0,
            visible: Vec::new(),
            horizon: Vec::new(),
            new_faces: Vec::new(),
            start_of: vec![NONE; n],
            start_stamp: vec![0; n],
            stack: Vec::new(),
        }
    }

    /// Exact: is point `p` strictly above (outside) face `f`?
    #[inline]
    fn above(&self, f: u32, p: u32) -> bool {
        let v = self.faces[f as usize].v;
        let pt = |i: u32| coord3(self.pts[i as usize]);
        orient3d(pt(v[0]), pt(v[1]), pt(v[2]), pt(p)) < 0.0
    }

    /// Float height of `p` above face `f` and a bound on its error.
    #[inline]
    fn height(&self, f: u32, p: u32) -> (f64, f64) {
        let face = &self.faces[f as usize];
        let rel = sub(self.pts[p as usize], self.pts[face.v[0] as usize]);
        (dot(face.normal, rel), face.err_k * norm(rel))
    }

    /// Allocates a face (recycling dead slots) with its float plane.
    fn alloc_face(&mut self, v: [u32; 3]) -> u32 {
        let (a, b, c) = (self.pts[v[0] as usize], self.pts[v[1] as usize], self.pts[v[2] as usize]);
        let e1 = sub(b, a);
        let e2 = sub(c, a);
        let n = cross(e1, e2);
        let len = norm(n);
        // Cross-product components carry an absolute error of a few eps * |e1| |e2|; relative
        // to |n| that is the normal's angular error, which scales the height error with distance.
        let (normal, err_k) = if len > 0.0 && len.is_finite() {
            (scale(n, 1.0 / len), 8.0 * f64::EPSILON * norm(e1) * norm(e2) / len + 4.0 * f64::EPSILON)
        } else {
            ([0.0; 3], f64::INFINITY)
        };
        let face = Face {
            v,
            adj: [NONE; 3],
            normal,
            err_k,
            head: NONE,
            furthest: NONE,
            furthest_h: f64::NEG_INFINITY,
            visit: 0,
            visible: false,
            alive: true,
        };
        match self.free.pop() {
            Some(id) => {
                self.faces[id as usize] = face;
                id
            }
            None => {
                self.faces.push(face);
                (self.faces.len() - 1) as u32
            }
        }
    }

    /// Does the projection of `p` onto face `f`'s plane fall inside the triangle? Decided
    /// exactly against the three planes through an edge along the float normal (each contains
    /// its edge exactly, so the test is consistent however thin the triangle). Together with a
    /// small height this bounds the *distance* from `p` to the face, hence to the hull; a small
    /// height alone would not (near a sharp edge, or beyond the tip of a needle, a point can be
    /// far outside yet barely above the face's plane).
    fn projects_into(&self, f: u32, p: u32) -> bool {
        let face = &self.faces[f as usize];
        let pt = |i: u32| coord3(self.pts[i as usize]);
        let q = pt(p);
        (0..3).all(|k| {
            let (a, b, c) = (face.v[k], face.v[(k + 1) % 3], face.v[(k + 2) % 3]);
            let up = coord3(add(self.pts[a as usize], face.normal));
            let side_c = orient3d(pt(a), pt(b), up, pt(c));
            let side_q = orient3d(pt(a), pt(b), up, q);
            side_c != 0.0 && (side_q == 0.0 || (side_q > 0.0) == (side_c > 0.0))
        })
    }

    /// Puts `p` into the outside set of the face among `candidates` it is highest above (only
    /// faces it is strictly above count). It is dropped instead when it is above none (it is
    /// inside) or when one of them provably lies within [`DROP_SLACK`] tolerances of it (see
    /// [`Self::projects_into`]): dropping such points keeps nearly coplanar clouds from turning
    /// into thousands of needle-thin triangles, at a cost below the tolerance.
    fn assign(&mut self, p: u32, candidates: &[u32]) {
        let mut keep: Option<(u32, f64)> = None;
        for &f in candidates {
            if !self.above(f, p) {
                continue;
            }
            let (h, err) = self.height(f, p);
            if h - err > DROP_SLACK * self.tol {
                // Certainly too far outside the hull (which is below this plane) to drop.
                keep = Some((f, h));
                break;
            }
            if h + err <= DROP_SLACK * self.tol && self.projects_into(f, p) {
                return;
            }
            if keep.is_none_or(|(_, best)| h > best) {
                keep = Some((f, h));
            }
        }
        if let Some((f, h)) = keep {
            let face = &mut self.faces[f as usize];
            self.next[p as usize] = face.head;
            face.head = p;
            if h > face.furthest_h || face.furthest == NONE {
                face.furthest_h = h;
                face.furthest = p;
            }
        }
    }

    /// Builds the initial tetrahedron (outward oriented) and distributes the points.
    pub(super) fn init(&mut self, simplex: [u32; 4]) -> Result<(), HullError> {
        let [a, b, c, d] = simplex;
        let mut tris = [[a, b, c], [a, d, b], [a, c, d], [b, d, c]];
        let opposite = [d, c, b, a];
        for (t, &o) in tris.iter_mut().zip(&opposite) {
            let pt = |i: u32| coord3(self.pts[i as usize]);
            let s = orient3d(pt(t[0]), pt(t[1]), pt(t[2]), pt(o));
            if s == 0.0 {
                return Err(HullError::Internal("degenerate initial simplex"));
            }
            if s < 0.0 {
                t.swap(1, 2);
            }
        }
        let ids: Vec<u32> = tris.iter().map(|&t| self.alloc_face(t)).collect();
        for &f in &ids {
            for k in 0..3 {
                let (from, to) = {
                    let v = self.faces[f as usize].v;
                    (v[k], v[(k + 1) % 3])
                };
                let g =
                    ids.iter().copied().find(|&g| g != f && edge_index(&self.faces[g as usize].v, to, from).is_some());
                match g {
                    Some(g) => self.faces[f as usize].adj[k] = g,
                    None => return Err(HullError::Internal("initial simplex not closed")),
                }
            }
        }
        for p in 0..self.pts.len() as u32 {
            if !simplex.contains(&p) {
                self.assign(p, &ids);
            }
        }
        self.stack.extend(ids.iter().copied().filter(|&f| self.faces[f as usize].head != NONE));
        Ok(())
    }

    /// Main loop: repeatedly adds the farthest outside point of some face.
    pub(super) fn run(&mut self) -> Result<(), HullError> {
        let mut budget = self.pts.len() + 1;
        while let Some(f) = self.stack.pop() {
            let face = &self.faces[f as usize];
            if !face.alive || face.head == NONE {
                continue;
            }
            if budget == 0 {
                return Err(HullError::Internal("quickhull made no progress"));
            }
            budget -= 1;
            let eye = face.furthest;
            self.add_point(eye, f)?;
        }
        Ok(())
    }

    /// Adds `eye` (strictly above face `start`): finds the visible faces, replaces them by a cone
    /// of new faces over the horizon and redistributes their outside points.
    fn add_point(&mut self, eye: u32, start: u32) -> Result<(), HullError> {
        self.find_visible(eye, start)?;
        self.build_cone(eye)?;
        let visible = std::mem::take(&mut self.visible);
        let new_faces = std::mem::take(&mut self.new_faces);
        for &f in &visible {
            let mut p = self.faces[f as usize].head;
            while p != NONE {
                let nxt = self.next[p as usize];
                if p != eye {
                    self.assign(p, &new_faces);
                }
                p = nxt;
            }
            let face = &mut self.faces[f as usize];
            face.alive = false;
            face.head = NONE;
            self.free.push(f);
        }
        self.stack.extend(new_faces.iter().copied().filter(|&f| self.faces[f as usize].head != NONE));
        self.visible = visible;
        self.new_faces = new_faces;
        Ok(())
    }

    /// Breadth-first search of the faces `eye` is strictly above, recording the horizon edges
    /// (visible face edge `a -> b`, invisible neighbour). With exact predicates the visible set is
    /// a disk, so its boundary is one simple cycle.
    fn find_visible(&mut self, eye: u32, start: u32) -> Result<(), HullError> {
        self.stamp = self.stamp.wrapping_add(1);
        let s = self.stamp;
        self.visible.clear();
        self.horizon.clear();
        {
            let f = &mut self.faces[start as usize];
            f.visit = s;
            f.visible = true;
        }
        self.visible.push(start);
        let mut i = 0;
        while i < self.visible.len() {
            let f = self.visible[i];
            i += 1;
            let face = self.faces[f as usize];
            for k in 0..3 {
                let g = face.adj[k];
                if g == NONE || !self.faces.get(g as usize).is_some_and(|x| x.alive) {
                    return Err(HullError::Internal("broken face adjacency"));
                }
                if self.faces[g as usize].visit != s {
                    let vis = self.above(g, eye);
                    let gf = &mut self.faces[g as usize];
                    gf.visit = s;
                    gf.visible = vis;
                    if vis {
                        self.visible.push(g);
                    }
                }
                if !self.faces[g as usize].visible {
                    self.horizon.push((face.v[k], face.v[(k + 1) % 3], g));
                }
            }
        }
        Ok(())
    }

    /// Creates the cone of faces `(a, b, eye)` over the horizon and links them to each other and
    /// to the faces beyond the horizon.
    fn build_cone(&mut self, eye: u32) -> Result<(), HullError> {
        let s = self.stamp;
        self.new_faces.clear();
        let horizon = std::mem::take(&mut self.horizon);
        for &(a, b, g) in &horizon {
            let nf = self.alloc_face([a, b, eye]);
            let Some(j) = edge_index(&self.faces[g as usize].v, b, a) else {
                return Err(HullError::Internal("horizon edge missing in neighbour"));
            };
            self.faces[g as usize].adj[j] = nf;
            self.faces[nf as usize].adj[0] = g;
            if self.start_stamp[a as usize] == s {
                return Err(HullError::Internal("horizon is not a simple cycle"));
            }
            self.start_stamp[a as usize] = s;
            self.start_of[a as usize] = nf;
            self.new_faces.push(nf);
        }
        self.horizon = horizon;
        for i in 0..self.new_faces.len() {
            let nf = self.new_faces[i];
            let b = self.faces[nf as usize].v[1];
            if self.start_stamp[b as usize] != s {
                return Err(HullError::Internal("horizon is not closed"));
            }
            let m = self.start_of[b as usize];
            self.faces[nf as usize].adj[1] = m;
            self.faces[m as usize].adj[2] = nf;
        }
        Ok(())
    }

    /// The alive faces as a compact triangle mesh.
    pub(super) fn into_mesh(self) -> Result<TriMesh, HullError> {
        let mut id = vec![NONE; self.faces.len()];
        let mut tris = Vec::new();
        for (i, f) in self.faces.iter().enumerate() {
            if f.alive {
                id[i] = tris.len() as u32;
                tris.push(f.v);
            }
        }
        let mut adj = Vec::with_capacity(tris.len());
        for f in self.faces.iter().filter(|f| f.alive) {
            let mut a = [NONE; 3];
            for (slot, &g) in a.iter_mut().zip(&f.adj) {
                *slot = id.get(g as usize).copied().unwrap_or(NONE);
                if *slot == NONE {
                    return Err(HullError::Internal("face adjacent to a dead face"));
                }
            }
            adj.push(a);
        }
        Ok(TriMesh { tris, adj })
    }
}

/// Position `i` of the directed edge `from -> to` in triangle `v` (`v[i] == from`).
#[inline]
fn edge_index(v: &[u32; 3], from: u32, to: u32) -> Option<usize> {
    (0..3).find(|&i| v[i] == from && v[(i + 1) % 3] == to)
}
