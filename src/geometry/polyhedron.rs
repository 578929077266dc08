//! `ConvexPolyhedron`: a convex body in its own (local) frame with the face topology QLDPA needs.
//!
//! Everything is stored in flat, index-based arrays (CSR style) so that a query touches a few
//! cache lines per face and allocates nothing. All coordinates are in the body's local frame;
//! queries between two bodies pass the relative pose explicitly.
//!
//! Degenerate bodies are first-class:
//! - [`BodyKind::Solid`]: a 3D polytope; faces are convex polygons with outward unit normals.
//! - [`BodyKind::Polygon`]: a flat convex polygon, stored as two faces with the same vertices and
//!   opposite normals (front and back), each the other's only neighbour.
//! - [`BodyKind::Segment`] / [`BodyKind::Point`]: one face with 2 or 1 vertices and a zero normal.
//!   A zero normal means "visible from everywhere": the reciprocal-visibility test treats such a
//!   face as visible from any point, which is what the theory needs for a body with no interior.

use nalgebra::{Point3, Vector3};

use super::numerics::{loop_mean, newell_normal};

/// Index of a vertex of a [`ConvexPolyhedron`].
pub type VertexId = u32;
/// Index of a face of a [`ConvexPolyhedron`].
pub type FaceId = u32;

/// A plane `normal · x = offset` with a unit (or, for faces of segment and point bodies, zero) normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub offset: f64,
}

impl Plane {
    /// Signed height of `p` above the plane (positive on the side the normal points to).
    #[inline]
    pub fn height(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }
}

/// What kind of convex set a polyhedron is (its affine dimension).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyKind {
    Point,
    Segment,
    Polygon,
    Solid,
}

/// A feature of a body, used to say where a witness point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Feature {
    Vertex(VertexId),
    /// The edge between two vertices (smaller id first).
    Edge(VertexId, VertexId),
    Face(FaceId),
}

/// Why a set of faces does not make a valid convex polyhedron.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TopologyError {
    #[error("face {face} has {count} vertices; a {kind:?} body needs faces of {expected}")]
    FaceSize { face: usize, count: usize, kind: BodyKind, expected: &'static str },
    #[error("face {face} refers to vertex {vertex}, but there are only {vertex_count} vertices")]
    VertexOutOfRange { face: usize, vertex: u32, vertex_count: usize },
    #[error("face {face} repeats vertex {vertex}")]
    RepeatedVertex { face: usize, vertex: u32 },
    #[error("edge {from}->{to} is used by {count} faces in that direction (a closed surface needs exactly one)")]
    EdgeUse { from: u32, to: u32, count: usize },
    #[error("edge {from}->{to} of face {face} has no opposite half-edge: the surface is not closed")]
    OpenEdge { face: usize, from: u32, to: u32 },
    #[error("Euler's formula fails: V - E + F = {v} - {e} + {f} = {chi}, expected 2")]
    Euler { v: usize, e: usize, f: usize, chi: i64 },
    #[error("vertex {vertex} lies {height:e} above the plane of face {face} (tolerance {tolerance:e}): not convex")]
    NotConvex { face: usize, vertex: usize, height: f64, tolerance: f64 },
    #[error("face {face} normal is not outward (centroid lies {height:e} above it)")]
    InwardNormal { face: usize, height: f64 },
    #[error("face {face} is not planar: vertex {vertex} is {height:e} off its plane (tolerance {tolerance:e})")]
    NotPlanar { face: usize, vertex: u32, height: f64, tolerance: f64 },
    #[error("vertex {vertex} belongs to no face")]
    UnusedVertex { vertex: usize },
    #[error("face {face} has a degenerate normal")]
    DegenerateNormal { face: usize },
    #[error("a {kind:?} body needs {expected}, got {got}")]
    FaceCount { kind: BodyKind, expected: &'static str, got: usize },
}

/// A convex body with face topology: vertices, convex polygon faces (counter-clockwise seen from
/// outside), outward unit normals and plane offsets, face neighbours `N(F)` (faces sharing an edge
/// or only a vertex), faces per vertex and vertex adjacency.
#[derive(Clone, Debug)]
pub struct ConvexPolyhedron {
    kind: BodyKind,
    vertices: Vec<Point3<f64>>,
    /// CSR: face `f` has vertices `face_vertices[face_start[f]..face_start[f + 1]]`.
    face_start: Vec<u32>,
    face_vertices: Vec<VertexId>,
    /// Aligned with `face_vertices`: a contiguous copy of the vertex coordinates of each face, so
    /// polygon routines get a slice without gathering.
    face_points: Vec<Point3<f64>>,
    /// Polar-dual point of each face of a solid, `n_F / (h_F - n_F · c)` with `c` the centroid:
    /// `(x - c) · dual_F` is largest on the face through which the ray from `c` to `x` leaves the
    /// body, and it exceeds 1 exactly when `x` is outside. Maximising this linear function over the
    /// dual polytope's vertices by hill climbing on face adjacency is exact. Zero for non-solids.
    face_dual: Vec<Vector3<f64>>,
    /// Aligned with `face_vertices`: the face across the edge from vertex `i` to vertex `i + 1`
    /// of the face (the other face of that edge). For point and segment bodies: the face itself.
    face_edge_opposite: Vec<FaceId>,
    planes: Vec<Plane>,
    /// CSR: faces sharing an edge or a vertex with `f`, excluding `f`.
    neighbor_start: Vec<u32>,
    neighbors: Vec<FaceId>,
    /// CSR: faces containing vertex `v`.
    vertex_face_start: Vec<u32>,
    vertex_faces: Vec<FaceId>,
    /// CSR: vertices joined to `v` by an edge.
    vertex_adj_start: Vec<u32>,
    vertex_adj: Vec<VertexId>,
    /// Mean of the vertices: inside the body (in its relative interior for flat bodies).
    centroid: Point3<f64>,
    aabb_min: Point3<f64>,
    aabb_max: Point3<f64>,
    /// Start hints for hill climbing, by direction (empty for small bodies).
    direction_map: DirectionMap,
    /// Largest absolute coordinate: the magnitude that sets rounding errors.
    magnitude: f64,
    /// Geometric tolerance at rounding level for this body: what "on a plane" means.
    tolerance: f64,
}

/// Relative rounding tolerance used throughout the geometry: a small multiple of the machine
/// epsilon, applied to the magnitude of the coordinates involved.
pub const ROUNDING_FACTOR: f64 = 64.0 * f64::EPSILON;

impl ConvexPolyhedron {
    /// Builds a polyhedron from vertices and face loops (counter-clockwise seen from outside) and
    /// derives all topology. The faces must describe a closed convex surface (for `Solid`), two
    /// opposite copies of one polygon (`Polygon`), or one 2-vertex / 1-vertex face (`Segment`,
    /// `Point`). Checked with [`ConvexPolyhedron::validate`] by the hull builder and in tests.
    pub fn from_faces(
        kind: BodyKind,
        vertices: Vec<Point3<f64>>,
        faces: &[Vec<VertexId>],
    ) -> Result<Self, TopologyError> {
        let nv = vertices.len();
        let expected_faces = match kind {
            BodyKind::Point | BodyKind::Segment => (faces.len() == 1, "exactly 1 face"),
            BodyKind::Polygon => (faces.len() == 2, "exactly 2 faces"),
            BodyKind::Solid => (faces.len() >= 4, "at least 4 faces"),
        };
        if !expected_faces.0 {
            return Err(TopologyError::FaceCount { kind, expected: expected_faces.1, got: faces.len() });
        }
        // Repeated vertices within a face: a stamp per vertex keeps this linear in the face size.
        let mut stamp = vec![u32::MAX; nv];
        for (fi, f) in faces.iter().enumerate() {
            let ok = match kind {
                BodyKind::Point => f.len() == 1,
                BodyKind::Segment => f.len() == 2,
                _ => f.len() >= 3,
            };
            if !ok {
                let expected = match kind {
                    BodyKind::Point => "1 vertex",
                    BodyKind::Segment => "2 vertices",
                    _ => "3 or more vertices",
                };
                return Err(TopologyError::FaceSize { face: fi, count: f.len(), kind, expected });
            }
            for &v in f.iter() {
                if v as usize >= nv {
                    return Err(TopologyError::VertexOutOfRange { face: fi, vertex: v, vertex_count: nv });
                }
                if stamp[v as usize] == fi as u32 {
                    return Err(TopologyError::RepeatedVertex { face: fi, vertex: v });
                }
                stamp[v as usize] = fi as u32;
            }
        }

        let mut face_start = Vec::with_capacity(faces.len() + 1);
        let mut face_vertices = Vec::new();
        face_start.push(0u32);
        for f in faces {
            face_vertices.extend_from_slice(f);
            face_start.push(face_vertices.len() as u32);
        }

        // Bounding box, magnitude, centroid.
        let mut aabb_min = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut aabb_max = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut sum: Vector3<f64> = Vector3::zeros();
        let mut magnitude: f64 = 0.0;
        for p in &vertices {
            aabb_min = aabb_min.inf(p);
            aabb_max = aabb_max.sup(p);
            sum += p.coords;
            magnitude = magnitude.max(p.coords.amax());
        }
        let centroid = if nv > 0 { Point3::from(sum / nv as f64) } else { Point3::origin() };
        let extent = (aabb_max - aabb_min).amax().max(0.0);
        // Rounding errors scale with the magnitude of the coordinates (an offset of 1e6 costs
        // 1e6 * eps); the extent keeps the tolerance meaningful for tiny bodies at the origin.
        let tolerance = ROUNDING_FACTOR * magnitude.max(extent).max(f64::MIN_POSITIVE);

        // Planes (Newell's method: robust for nearly degenerate polygons).
        let mut planes = Vec::with_capacity(faces.len());
        for (fi, f) in faces.iter().enumerate() {
            let plane = match kind {
                BodyKind::Point | BodyKind::Segment => Plane { normal: Vector3::zeros(), offset: 0.0 },
                _ => {
                    // Relative to the face's vertex mean: the products then carry rounding of
                    // the face's size, not of its distance from the origin, which keeps long
                    // thin faces far from the origin accurate.
                    let vertex = |i: usize| vertices[f[i] as usize].coords;
                    let c = loop_mean(f.len(), vertex);
                    let Some(n) = newell_normal(f.len(), vertex, &c) else {
                        return Err(TopologyError::DegenerateNormal { face: fi });
                    };
                    Plane { normal: n, offset: n.dot(&c) }
                }
            };
            planes.push(plane);
        }

        // Half-edge map: (from, to) -> face. Sorted vector, no hashing.
        let mut half_edges: Vec<(u32, u32, u32)> = Vec::with_capacity(face_vertices.len());
        if matches!(kind, BodyKind::Solid | BodyKind::Polygon) {
            for (fi, f) in faces.iter().enumerate() {
                for i in 0..f.len() {
                    half_edges.push((f[i], f[(i + 1) % f.len()], fi as u32));
                }
            }
            half_edges.sort_unstable();
            for w in half_edges.windows(2) {
                if w[0].0 == w[1].0 && w[0].1 == w[1].1 {
                    let count = half_edges.iter().filter(|h| h.0 == w[0].0 && h.1 == w[0].1).count();
                    return Err(TopologyError::EdgeUse { from: w[0].0, to: w[0].1, count });
                }
            }
        }
        let mut face_edge_opposite = Vec::with_capacity(face_vertices.len());
        for (fi, f) in faces.iter().enumerate() {
            for i in 0..f.len() {
                let opposite = match kind {
                    BodyKind::Point | BodyKind::Segment => fi as u32,
                    _ => {
                        let (from, to) = (f[i], f[(i + 1) % f.len()]);
                        match half_edges.binary_search_by(|h| (h.0, h.1).cmp(&(to, from))) {
                            Ok(k) => half_edges[k].2,
                            Err(_) => return Err(TopologyError::OpenEdge { face: fi, from, to }),
                        }
                    }
                };
                face_edge_opposite.push(opposite);
            }
        }

        // Faces per vertex.
        let mut counts = vec![0u32; nv];
        for &v in &face_vertices {
            counts[v as usize] += 1;
        }
        if let Some(v) = counts.iter().position(|&c| c == 0) {
            return Err(TopologyError::UnusedVertex { vertex: v });
        }
        let vertex_face_start = prefix_sums(&counts);
        let mut fill = vertex_face_start.clone();
        let mut vertex_faces = vec![0u32; face_vertices.len()];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                vertex_faces[fill[v as usize] as usize] = fi as u32;
                fill[v as usize] += 1;
            }
        }

        // Vertex adjacency: edges of the faces (for a point body: none).
        let mut edges: Vec<(u32, u32)> = Vec::new();
        for f in faces {
            if f.len() >= 2 {
                let m = if f.len() == 2 { 1 } else { f.len() };
                for i in 0..m {
                    let (a, b) = (f[i], f[(i + 1) % f.len()]);
                    edges.push((a.min(b), a.max(b)));
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut counts = vec![0u32; nv];
        for &(a, b) in &edges {
            counts[a as usize] += 1;
            counts[b as usize] += 1;
        }
        let vertex_adj_start = prefix_sums(&counts);
        let mut fill = vertex_adj_start.clone();
        let mut vertex_adj = vec![0u32; edges.len() * 2];
        for &(a, b) in &edges {
            vertex_adj[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
            vertex_adj[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }

        // Face neighbours N(F): faces sharing at least one vertex, excluding F.
        let mut neighbor_start = Vec::with_capacity(faces.len() + 1);
        let mut neighbors = Vec::new();
        neighbor_start.push(0u32);
        let mut scratch: Vec<u32> = Vec::new();
        for (fi, f) in faces.iter().enumerate() {
            scratch.clear();
            for &v in f {
                let (s, e) = (vertex_face_start[v as usize], vertex_face_start[v as usize + 1]);
                scratch.extend(vertex_faces[s as usize..e as usize].iter().copied().filter(|&g| g != fi as u32));
            }
            scratch.sort_unstable();
            scratch.dedup();
            neighbors.extend_from_slice(&scratch);
            neighbor_start.push(neighbors.len() as u32);
        }

        let face_points: Vec<Point3<f64>> = face_vertices.iter().map(|&v| vertices[v as usize]).collect();
        let face_dual: Vec<Vector3<f64>> = planes
            .iter()
            .map(|pl| {
                let depth = pl.offset - pl.normal.dot(&centroid.coords);
                if kind == BodyKind::Solid && depth > 0.0 {
                    pl.normal / depth
                } else {
                    Vector3::zeros()
                }
            })
            .collect();

        let mut body = ConvexPolyhedron {
            kind,
            vertices,
            face_start,
            face_vertices,
            face_points,
            face_dual,
            face_edge_opposite,
            planes,
            neighbor_start,
            neighbors,
            vertex_face_start,
            vertex_faces,
            vertex_adj_start,
            vertex_adj,
            centroid,
            aabb_min,
            aabb_max,
            direction_map: DirectionMap::default(),
            magnitude,
            tolerance,
        };
        body.direction_map = DirectionMap::build(&body);
        Ok(body)
    }

    /// A vertex near the support vertex in direction `dir`: where hill climbing should start.
    #[inline]
    pub fn support_start(&self, dir: &Vector3<f64>) -> VertexId {
        self.direction_map.lookup(dir).map_or(0, |c| c.0)
    }

    /// A face near the one the ray from the centroid in direction `dir` leaves by.
    #[inline]
    pub fn ray_face_start(&self, dir: &Vector3<f64>) -> FaceId {
        self.direction_map.lookup(dir).map_or(0, |c| c.1)
    }

    /// Support vertex in direction `dir` (hill climbing from the direction map's hint).
    #[inline]
    pub fn support_vertex(&self, dir: &Vector3<f64>) -> (VertexId, usize) {
        self.support_vertex_from(dir, self.support_start(dir))
    }

    #[inline]
    pub fn kind(&self) -> BodyKind {
        self.kind
    }
    #[inline]
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }
    #[inline]
    pub fn vertex(&self, v: VertexId) -> &Point3<f64> {
        &self.vertices[v as usize]
    }
    #[inline]
    pub fn num_vertices(&self) -> usize {
        self.vertices.len()
    }
    #[inline]
    pub fn num_faces(&self) -> usize {
        self.planes.len()
    }
    /// Number of distinct edges (for a segment: 1; for a point: 0).
    pub fn num_edges(&self) -> usize {
        self.vertex_adj.len() / 2
    }
    /// Vertex ids of face `f`, counter-clockwise seen from outside (along its normal).
    #[inline]
    pub fn face(&self, f: FaceId) -> &[VertexId] {
        let s = self.face_start[f as usize] as usize;
        let e = self.face_start[f as usize + 1] as usize;
        &self.face_vertices[s..e]
    }
    /// Coordinates of the vertices of face `f` (same order as [`Self::face`]).
    #[inline]
    pub fn face_points(&self, f: FaceId) -> &[Point3<f64>] {
        let s = self.face_start[f as usize] as usize;
        let e = self.face_start[f as usize + 1] as usize;
        &self.face_points[s..e]
    }
    /// For each edge `i -> i+1` of face `f`, the face on the other side of that edge.
    #[inline]
    pub fn face_edge_opposites(&self, f: FaceId) -> &[FaceId] {
        let s = self.face_start[f as usize] as usize;
        let e = self.face_start[f as usize + 1] as usize;
        &self.face_edge_opposite[s..e]
    }
    #[inline]
    pub fn plane(&self, f: FaceId) -> &Plane {
        &self.planes[f as usize]
    }
    #[inline]
    pub fn planes(&self) -> &[Plane] {
        &self.planes
    }
    /// `N(F)`: faces sharing an edge or only a vertex with `f`.
    #[inline]
    pub fn face_neighbors(&self, f: FaceId) -> &[FaceId] {
        let s = self.neighbor_start[f as usize] as usize;
        let e = self.neighbor_start[f as usize + 1] as usize;
        &self.neighbors[s..e]
    }
    /// Faces containing vertex `v`.
    #[inline]
    pub fn vertex_faces(&self, v: VertexId) -> &[FaceId] {
        let s = self.vertex_face_start[v as usize] as usize;
        let e = self.vertex_face_start[v as usize + 1] as usize;
        &self.vertex_faces[s..e]
    }
    /// Vertices joined to `v` by an edge.
    #[inline]
    pub fn vertex_neighbors(&self, v: VertexId) -> &[VertexId] {
        let s = self.vertex_adj_start[v as usize] as usize;
        let e = self.vertex_adj_start[v as usize + 1] as usize;
        &self.vertex_adj[s..e]
    }
    /// Mean of the vertices; lies inside the body (relative interior for flat bodies).
    #[inline]
    pub fn centroid(&self) -> &Point3<f64> {
        &self.centroid
    }
    /// Axis-aligned bounding box in the local frame: (min, max).
    pub fn aabb(&self) -> (Point3<f64>, Point3<f64>) {
        (self.aabb_min, self.aabb_max)
    }
    /// Largest absolute coordinate of any vertex (local frame).
    #[inline]
    pub fn magnitude(&self) -> f64 {
        self.magnitude
    }
    /// Diagonal of the bounding box: the body's size.
    pub fn size(&self) -> f64 {
        (self.aabb_max - self.aabb_min).norm()
    }
    /// Rounding-level tolerance of this body (absolute, local frame units).
    #[inline]
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Vertex of maximum `dir · x`, by hill climbing on vertex adjacency from `start`
    /// (exact for a convex polytope: a local maximum on its edge graph is global).
    /// Bounded by the vertex count; returns the vertex and the number of steps taken.
    pub fn support_vertex_from(&self, dir: &Vector3<f64>, start: VertexId) -> (VertexId, usize) {
        let mut best = start;
        let mut best_val = dir.dot(&self.vertices[best as usize].coords);
        let mut steps = 0usize;
        let limit = self.vertices.len() + 1;
        loop {
            let mut improved = false;
            for &w in self.vertex_neighbors(best) {
                let val = dir.dot(&self.vertices[w as usize].coords);
                if val > best_val {
                    best_val = val;
                    best = w;
                    improved = true;
                }
            }
            steps += 1;
            if !improved || steps >= limit {
                return (best, steps);
            }
        }
    }

    /// The face through which the ray from the centroid towards `x` leaves a solid body, found by
    /// hill climbing on the polar-dual vertices from face `start`, with its ray parameter
    /// `(x - c) · dual_F` (> 1 iff `x` is outside) and the number of steps. Bounded by the face count.
    pub fn ray_face_from(&self, x: &Point3<f64>, start: FaceId) -> (FaceId, f64, usize) {
        let rel = x - self.centroid;
        let mut best = start;
        let mut best_val = rel.dot(&self.face_dual[best as usize]);
        let mut steps = 0usize;
        let limit = self.planes.len() + 1;
        loop {
            let mut improved = false;
            for &g in self.face_edge_opposites(best) {
                let val = rel.dot(&self.face_dual[g as usize]);
                if val > best_val {
                    best_val = val;
                    best = g;
                    improved = true;
                }
            }
            steps += 1;
            if !improved || steps >= limit {
                return (best, best_val, steps);
            }
        }
    }

    /// Whether the point `at` of `feature` is a support point in unit direction `dir` (local
    /// frame): every vertex of the feature is a local maximum along `dir` among its edge
    /// neighbours and no higher than `at`, to `tol`. On a convex polytope the local condition is
    /// global (a vertex with no higher neighbour is a support vertex), so this proves
    /// `max_body dir · x <= dir · at + tol`. A face whose normal is `dir` supports by definition.
    pub fn feature_supports(&self, feature: Feature, dir: &Vector3<f64>, at: &Point3<f64>, tol: f64) -> bool {
        let h_at = dir.dot(&at.coords);
        let check = |v: VertexId| {
            let h = dir.dot(&self.vertices[v as usize].coords);
            h <= h_at + tol
                && self.vertex_neighbors(v).iter().all(|&w| dir.dot(&self.vertices[w as usize].coords) <= h + tol)
        };
        match feature {
            Feature::Vertex(v) => check(v),
            Feature::Edge(p, q) => check(p) && check(q),
            Feature::Face(f) => {
                let n = self.planes[f as usize].normal;
                if n != Vector3::zeros() && (n - dir).norm() <= 4.0 * f64::EPSILON {
                    return true;
                }
                self.face(f).iter().all(|&v| check(v))
            }
        }
    }

    /// Brute-force `max dir · x` over all vertices; for tests and for small bodies.
    pub fn support_value_scan(&self, dir: &Vector3<f64>) -> f64 {
        self.vertices.iter().map(|p| dir.dot(&p.coords)).fold(f64::NEG_INFINITY, f64::max)
    }

    /// Largest signed height of `p` above any face plane (brute force over faces).
    /// Positive: outside a solid body. Only meaningful for `Solid` and `Polygon` bodies.
    pub fn max_face_height(&self, p: &Point3<f64>) -> f64 {
        self.planes.iter().map(|pl| pl.height(p)).fold(f64::NEG_INFINITY, f64::max)
    }

    /// Enclosed volume (0 for flat and lower-dimensional bodies).
    pub fn volume(&self) -> f64 {
        if self.kind != BodyKind::Solid {
            return 0.0;
        }
        let o = self.centroid.coords;
        let mut vol = 0.0;
        for f in 0..self.num_faces() as u32 {
            let ids = self.face(f);
            let p0 = self.vertices[ids[0] as usize].coords - o;
            for i in 1..ids.len() - 1 {
                let p1 = self.vertices[ids[i] as usize].coords - o;
                let p2 = self.vertices[ids[i + 1] as usize].coords - o;
                vol += p0.dot(&p1.cross(&p2));
            }
        }
        vol / 6.0
    }
}

mod validation;
pub(crate) use validation::Slack;

/// Cube map of directions to hill-climbing start points: each of the 6 cube faces is split into
/// `grid × grid` cells; a cell stores the support vertex and the ray face of its centre direction.
/// A lookup is O(1), and the walk from the hint is short because neighbouring directions have
/// nearby supports. Only built for bodies large enough for walks to matter.
#[derive(Clone, Debug, Default)]
struct DirectionMap {
    grid: usize,
    cells: Vec<(VertexId, FaceId)>,
}

/// Cells per cube-face side: about sqrt(V) / 4, so that the walk from a hint stays short on
/// quasi-spherical bodies (whose walks grow like sqrt(V)), between 8 and 64.
fn direction_grid(num_vertices: usize) -> usize {
    (((num_vertices as f64).sqrt() / 4.0) as usize).clamp(8, 64)
}
const DIRECTION_MAP_MIN_VERTICES: usize = 48;

impl DirectionMap {
    fn build(body: &ConvexPolyhedron) -> Self {
        if body.num_vertices() < DIRECTION_MAP_MIN_VERTICES {
            return DirectionMap::default();
        }
        let g = direction_grid(body.num_vertices());
        let mut cells = Vec::with_capacity(6 * g * g);
        let (mut v, mut f) = (0u32, 0u32);
        for face in 0..6 {
            for i in 0..g {
                for j in 0..g {
                    let u = (i as f64 + 0.5) / g as f64 * 2.0 - 1.0;
                    let w = (j as f64 + 0.5) / g as f64 * 2.0 - 1.0;
                    let dir = cube_direction(face, u, w);
                    v = body.support_vertex_from(&dir, v).0;
                    if body.kind == BodyKind::Solid {
                        f = body.ray_face_from(&(body.centroid + dir), f).0;
                    }
                    cells.push((v, f));
                }
            }
        }
        DirectionMap { grid: g, cells }
    }

    #[inline]
    fn lookup(&self, d: &Vector3<f64>) -> Option<(VertexId, FaceId)> {
        if self.cells.is_empty() {
            return None;
        }
        let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
        let (face, major, u, w) = if ax >= ay && ax >= az {
            (if d.x >= 0.0 { 0 } else { 1 }, ax, d.y, d.z)
        } else if ay >= az {
            (if d.y >= 0.0 { 2 } else { 3 }, ay, d.x, d.z)
        } else {
            (if d.z >= 0.0 { 4 } else { 5 }, az, d.x, d.y)
        };
        if major.is_nan() || major <= 0.0 {
            return Some(self.cells[0]);
        }
        let n = self.grid;
        let cell = |t: f64| (((t / major + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
        Some(self.cells[(face * n + cell(u)) * n + cell(w)])
    }
}

/// The (unnormalised) direction through point `(u, w)` of cube face `face` (0..6: +x, -x, +y, -y,
/// +z, -z), with `u`, `w` the two other coordinates: the cube-map parametrisation of directions.
pub fn cube_direction(face: usize, u: f64, w: f64) -> Vector3<f64> {
    match face {
        0 => Vector3::new(1.0, u, w),
        1 => Vector3::new(-1.0, u, w),
        2 => Vector3::new(u, 1.0, w),
        3 => Vector3::new(u, -1.0, w),
        4 => Vector3::new(u, w, 1.0),
        _ => Vector3::new(u, w, -1.0),
    }
}

fn prefix_sums(counts: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(counts.len() + 1);
    let mut acc = 0u32;
    out.push(0);
    for &c in counts {
        acc += c;
        out.push(acc);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> ConvexPolyhedron {
        let v: Vec<Point3<f64>> =
            (0..8).map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
        let faces = vec![
            vec![0, 2, 3, 1], // z = 0, normal -z
            vec![4, 5, 7, 6], // z = 1
            vec![0, 1, 5, 4], // y = 0
            vec![2, 6, 7, 3], // y = 1
            vec![0, 4, 6, 2], // x = 0
            vec![1, 3, 7, 5], // x = 1
        ];
        ConvexPolyhedron::from_faces(BodyKind::Solid, v, &faces).unwrap()
    }

    #[test]
    fn cube_topology() {
        let c = cube();
        c.validate(1.0).unwrap();
        assert_eq!(c.num_edges(), 12);
        // Every face of a cube touches every other face but the opposite one.
        for f in 0..6 {
            assert_eq!(c.face_neighbors(f).len(), 4);
        }
        assert!((c.volume() - 1.0).abs() < 1e-15);
        assert_eq!(c.vertex_faces(0).len(), 3);
        assert_eq!(c.vertex_neighbors(7).len(), 3);
        let (v, _) = c.support_vertex_from(&Vector3::new(1.0, 1.0, 1.0), 0);
        assert_eq!(v, 7);
    }

    #[test]
    fn open_surface_is_rejected() {
        let v: Vec<Point3<f64>> =
            (0..8).map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
        let faces = vec![vec![0, 2, 3, 1], vec![4, 5, 7, 6], vec![0, 1, 5, 4], vec![2, 6, 7, 3], vec![0, 4, 6, 2]];
        let err = ConvexPolyhedron::from_faces(BodyKind::Solid, v, &faces).unwrap_err();
        assert!(matches!(err, TopologyError::OpenEdge { .. }), "{err}");
    }
}
