//! The scene: robot links and static obstacles as convex hulls, the pairs to monitor, and forward
//! kinematics. This is the only part of the crate that reads robot files.
//!
//! Building a [`Scene`] (once, at start-up):
//! 1. the URDF is read ([`RobotModel`], from a file or a string; xacro is not expanded);
//! 2. the config's pairs are resolved ([`SceneConfig`]: explicit pairs, link groups minus adjacent
//!    links, minus the SRDF's `disable_collisions`, minus exclusions; obstacles against links), with
//!    every link name checked;
//! 3. only the links and obstacles that appear in a pair are loaded: every `<collision>` element of
//!    such a link (meshes with `scale`, primitives) is placed at its `origin` in the link frame and
//!    the union becomes **one convex hull per link** ([`LinkBody`]);
//! 4. optionally, hulls are simplified conservatively (the simplified hull contains the exact one).
//!
//! Direction of every approximation: a body always *contains* its true collision geometry (the
//! convex hull of a mesh contains the mesh; sphere, cylinder and capsule polyhedra contain the
//! shape; simplified hulls contain the exact hull). So a distance between two bodies never
//! overstates the true clearance; it understates it by at most the two bodies'
//! [`LinkBody::approximation_error`] (plus, for non-convex meshes, the gap the convex hull fills).

pub mod cloud;
pub mod config;
pub mod export;
pub mod hull_command;
pub mod kinematics;
pub mod mesh;
pub mod pairs;
pub mod primitives;
pub mod resolve;
pub mod simplify;
pub mod srdf;
pub mod urdf;
pub mod xml_limits;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Vector3};

use crate::geometry::{convex_hull, BodyKind, ConvexPolyhedron};
use crate::limits::{check_coordinate, CoordinateError};

pub use config::{ConfigError, GroupConfig, LinkSet, ObstacleConfig, OriginConfig, SceneConfig, ShapeConfig, SimplifyConfig};
pub use kinematics::{JointKind, Kinematics, KinematicsError, LinkPoses};
pub use mesh::{MeshError, MeshFileInfo, MeshFormat, MeshLimits};
pub use pairs::{GroupReport, PairOrigin, PairsReport};
pub use primitives::PrimitiveError;
pub use resolve::{PackageSearch, RelativePaths, ResolveError};
pub use simplify::{SimplifyReport, SimplifyTarget};
pub use srdf::{DisabledPair, SrdfError};
pub use urdf::{RobotModel, UrdfError, UrdfSource};

/// A body of the scene, named for messages: `link "x"` or `obstacle "y"`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum BodyName {
    Link(String),
    Obstacle(String),
}

impl std::fmt::Display for BodyName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BodyName::Link(n) => write!(f, "link {n:?}"),
            BodyName::Obstacle(n) => write!(f, "obstacle {n:?}"),
        }
    }
}

/// Why a scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Srdf(#[from] SrdfError),
    #[error("no URDF given: pass --urdf or set `urdf:` in the config {config}")]
    NoUrdf { config: String },
    #[error("{body}: collision {element}: mesh {uri:?}: {reason}")]
    MeshNotFound { body: BodyName, element: usize, uri: String, tried: Vec<PathBuf>, reason: ResolveError },
    #[error("{body}: collision {element}: mesh {uri:?} ({}): {source}", path.display())]
    Mesh { body: BodyName, element: usize, uri: String, path: PathBuf, source: MeshError },
    #[error("{body}: collision {element}: mesh {uri:?} has an invalid scale {scale:?} (must be finite and non-zero)")]
    Scale { body: BodyName, element: usize, uri: String, scale: [f64; 3] },
    #[error("{body}: collision {element}: {source}")]
    Primitive { body: BodyName, element: usize, source: PrimitiveError },
    #[error("{body}: collision {element}: origin is not finite: xyz {xyz:?} rpy {rpy:?}")]
    Origin { body: BodyName, element: usize, xyz: [f64; 3], rpy: [f64; 3] },
    #[error("{body}: collision {element}: origin {attribute}: {source}")]
    OriginRange { body: BodyName, element: usize, attribute: &'static str, source: CoordinateError },
    #[error("{body}: collision {element}: mesh {uri:?} scaled by {scale:?} has vertex {vertex:?}: {source}")]
    MeshRange { body: BodyName, element: usize, uri: String, scale: [f64; 3], vertex: [f64; 3], source: CoordinateError },
    #[error("{body}: origin {attribute} in frame {frame:?}: {source}")]
    PlacementRange { body: BodyName, frame: String, attribute: &'static str, source: CoordinateError },
    #[error("the URDF's joints cannot place the links: {0}")]
    Kinematics(KinematicsError),
    #[error(
        "{body}: {points} distinct collision points remain after the interior cull, over the limit of {limit} \
         points a hull is built from (limits.max_hull_points, docs/reliability.md): decimate the mesh, or \
         raise the limit knowing that the hull's time and memory grow faster than its points"
    )]
    TooManyHullPoints { body: BodyName, points: usize, limit: usize },
    #[error("{body}: the convex hull of its {points} collision points failed: {message}")]
    Hull { body: BodyName, points: usize, message: String },
    #[error(
        "{body}: its collision geometry is degenerate: the hull of its {points} points is a {kind:?} \
         (no volume; sources: {}); a flat plate or single triangle is usually a broken export. \
         Fix the mesh, or set `allow_degenerate: true` in the config to monitor it as a {kind:?}",
        sources.join(", ")
    )]
    Degenerate { body: BodyName, kind: BodyKind, points: usize, sources: Vec<String> },
}

/// A body whose frame has no pose in the given [`LinkPoses`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{body}: no pose for its frame {frame:?}")]
pub struct PoseError {
    pub body: BodyName,
    pub frame: String,
}

/// Geometry of one collision element, as read.
#[derive(Clone, Debug, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceGeometry {
    Box { size: [f64; 3] },
    Sphere { radius: f64 },
    Cylinder { radius: f64, length: f64 },
    Capsule { radius: f64, length: f64 },
    Mesh { uri: String, scale: [f64; 3], file: MeshFileInfo },
}

impl std::fmt::Display for SourceGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SourceGeometry::Box { size } => write!(f, "box {} x {} x {}", size[0], size[1], size[2]),
            SourceGeometry::Sphere { radius } => write!(f, "sphere r {radius}"),
            SourceGeometry::Cylinder { radius, length } => write!(f, "cylinder r {radius} l {length}"),
            SourceGeometry::Capsule { radius, length } => write!(f, "capsule r {radius} l {length}"),
            SourceGeometry::Mesh { uri, scale, file } => {
                write!(f, "mesh {uri} -> {} ({}, {} triangles", file.path.display(), file.format.name(), file.triangles)?;
                if *scale != [1.0; 3] {
                    write!(f, ", scale {} {} {}", scale[0], scale[1], scale[2])?;
                }
                write!(f, ")")
            }
        }
    }
}

/// One collision element of a body: what it was, where it sits, what it contributed.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CollisionSource {
    /// Index among the link's `<collision>` elements (0 for an obstacle).
    pub element: usize,
    /// The element's `name` attribute.
    pub name: Option<String>,
    /// Element frame in the body frame (`origin`).
    #[serde(skip)]
    pub origin: Isometry3<f64>,
    pub geometry: SourceGeometry,
    /// Points it contributed to the hull (distinct mesh vertices or primitive points).
    pub points: usize,
    /// How far its polyhedron may reach beyond the true shape (0 for boxes and meshes).
    pub error: f64,
}

/// A monitored link: one convex hull in the link frame.
#[derive(Clone, Debug)]
pub struct LinkBody {
    pub name: String,
    pub hull: ConvexPolyhedron,
    pub sources: Vec<CollisionSource>,
    /// `hull ⊆ conv(true collision geometry) ⊕ B(approximation_error)`: the primitives' error
    /// plus the simplification bound.
    pub approximation_error: f64,
    pub simplification: Option<SimplifyReport>,
    /// Points given to the hull builder (after de-duplication and the interior cull).
    pub hull_input_points: usize,
    /// Distinct points of all elements before the cull.
    pub collision_points: usize,
    /// Reading meshes plus building (and simplifying) the hull.
    pub build_time: Duration,
}

/// A static obstacle: a hull in its own frame, fixed at `origin` in `frame`.
#[derive(Clone, Debug)]
pub struct ObstacleBody {
    pub name: String,
    /// A URDF link or `world`.
    pub frame: String,
    /// Obstacle frame in `frame`.
    pub origin: Isometry3<f64>,
    pub hull: ConvexPolyhedron,
    pub source: CollisionSource,
    pub approximation_error: f64,
    pub simplification: Option<SimplifyReport>,
    pub build_time: Duration,
}

/// Index of a body of the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyId {
    Link(usize),
    Obstacle(usize),
}

/// A pair to monitor.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MonitoredPair {
    pub a: BodyId,
    pub b: BodyId,
    pub origin: PairOrigin,
}

/// What building the scene took.
#[derive(Clone, Debug, Default)]
pub struct BuildReport {
    /// Wall time of the whole build (reading the URDF, config, SRDF, meshes; hulls).
    pub total_time: Duration,
    /// Wall time of loading meshes and building hulls (in parallel over links).
    pub hull_time: Duration,
    pub threads: usize,
    pub pairs: PairsReport,
    /// Links with collision geometry that appear in no pair (not loaded).
    pub skipped_links: Vec<String>,
    /// Mesh files read (each once).
    pub mesh_files: usize,
    pub mesh_bytes: u64,
}

/// Robot links and obstacles as hulls, the monitored pairs, and kinematics.
#[derive(Clone, Debug)]
pub struct Scene {
    robot_name: String,
    links: Vec<LinkBody>,
    obstacles: Vec<ObstacleBody>,
    pairs: Vec<MonitoredPair>,
    kinematics: Result<Kinematics, KinematicsError>,
    report: BuildReport,
    tolerance: f64,
}

/// Knobs of the geometry build (from the config).
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    pub tolerance: f64,
    pub allow_degenerate: bool,
    pub simplify: Option<SimplifyTarget>,
    pub limits: MeshLimits,
}

impl BuildOptions {
    pub fn from_config(cfg: &SceneConfig) -> Self {
        BuildOptions {
            tolerance: cfg.tolerance,
            allow_degenerate: cfg.allow_degenerate,
            simplify: cfg.simplify.map(|s| SimplifyTarget { max_vertices: s.max_vertices, tolerance: s.tolerance }),
            limits: cfg.limits,
        }
    }
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions { tolerance: 0.001, allow_degenerate: false, simplify: None, limits: MeshLimits::default() }
    }
}

/// Shared cache of mesh files read during one build (a file used by several links is read once).
#[derive(Default)]
pub struct MeshCache {
    files: Mutex<HashMap<PathBuf, Arc<mesh::MeshPoints>>>,
}

impl MeshCache {
    fn get(&self, path: &Path, limits: &MeshLimits) -> Result<(Arc<mesh::MeshPoints>, bool), MeshError> {
        if let Some(m) = self.files.lock().unwrap().get(path) {
            return Ok((m.clone(), false));
        }
        let m = Arc::new(mesh::load_mesh_points(path, limits)?);
        self.files.lock().unwrap().insert(path.to_path_buf(), m.clone());
        Ok((m, true))
    }
    fn totals(&self) -> (usize, u64) {
        let f = self.files.lock().unwrap();
        (f.len(), f.values().map(|m| m.file_bytes).sum())
    }
}

/// A body's collision points in its frame, with where they came from.
#[derive(Clone, Debug)]
pub struct BodyPoints {
    pub points: Vec<Point3<f64>>,
    pub sources: Vec<CollisionSource>,
    /// Largest error of a source.
    pub error: f64,
}

/// Where mesh URIs are looked up.
pub struct MeshContext<'a> {
    pub search: &'a PackageSearch,
    /// Folder of the file that names the mesh (URDF or config).
    pub base_dir: Option<&'a Path>,
    /// Whether relative paths may leave `base_dir` (only for files the local user wrote).
    pub relative: RelativePaths,
    pub cache: &'a MeshCache,
}

/// Points of one geometry in the element frame, with its source record (origin identity).
fn geometry_points(
    body: &BodyName,
    element: usize,
    geometry: &urdf_rs::Geometry,
    ctx: &MeshContext<'_>,
    opts: &BuildOptions,
) -> Result<(Vec<Point3<f64>>, SourceGeometry, f64), SceneError> {
    let prim = |r: Result<primitives::PrimitivePoints, PrimitiveError>| {
        r.map_err(|source| SceneError::Primitive { body: body.clone(), element, source })
    };
    Ok(match geometry {
        urdf_rs::Geometry::Box { size } => {
            let p = prim(primitives::box_points(size.0))?;
            (p.points, SourceGeometry::Box { size: size.0 }, p.error)
        }
        urdf_rs::Geometry::Sphere { radius } => {
            let p = prim(primitives::sphere_points(*radius, opts.tolerance))?;
            (p.points, SourceGeometry::Sphere { radius: *radius }, p.error)
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            let p = prim(primitives::cylinder_points(*radius, *length, opts.tolerance))?;
            (p.points, SourceGeometry::Cylinder { radius: *radius, length: *length }, p.error)
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            let p = prim(primitives::capsule_points(*radius, *length, opts.tolerance))?;
            (p.points, SourceGeometry::Capsule { radius: *radius, length: *length }, p.error)
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
                return Err(SceneError::Scale { body: body.clone(), element, uri: filename.clone(), scale });
            }
            let path = ctx.search.resolve_with(filename, ctx.base_dir, ctx.relative).map_err(|reason| SceneError::MeshNotFound {
                body: body.clone(),
                element,
                uri: filename.clone(),
                tried: reason.tried().to_vec(),
                reason,
            })?;
            let (m, _) = ctx.cache.get(&path, &opts.limits).map_err(|source| SceneError::Mesh {
                body: body.clone(),
                element,
                uri: filename.clone(),
                path: path.clone(),
                source,
            })?;
            let s = Vector3::from(scale);
            let mut points = Vec::with_capacity(m.points.len());
            for p in &m.points {
                let v = [p[0] as f64 * s.x, p[1] as f64 * s.y, p[2] as f64 * s.z];
                if let Some(source) = v.iter().find_map(|&c| check_coordinate(c).err()) {
                    return Err(SceneError::MeshRange { body: body.clone(), element, uri: filename.clone(), scale, vertex: v, source });
                }
                points.push(Point3::from(v));
            }
            let file = MeshFileInfo {
                uri: filename.clone(),
                path,
                format: m.format,
                file_bytes: m.file_bytes,
                triangles: m.triangles,
                distinct_vertices: m.points.len(),
                load_time: m.load_time,
            };
            (points, SourceGeometry::Mesh { uri: filename.clone(), scale, file }, 0.0)
        }
    })
}

/// A collision element's origin: finite, and its translation within the coordinate range (an
/// element placed at 1e14 m would put the body's points where rounding exceeds the distances).
fn check_origin(body: &BodyName, element: usize, o: &urdf_rs::Pose) -> Result<Isometry3<f64>, SceneError> {
    if !o.xyz.iter().chain(o.rpy.iter()).all(|v| v.is_finite()) {
        return Err(SceneError::Origin { body: body.clone(), element, xyz: o.xyz.0, rpy: o.rpy.0 });
    }
    // The translation is a coordinate; a finite angle places nothing far away.
    if let Some(source) = o.xyz.iter().find_map(|&v| check_coordinate(v).err()) {
        return Err(SceneError::OriginRange { body: body.clone(), element, attribute: "xyz", source });
    }
    Ok(kinematics::pose_from_urdf(o))
}

/// An obstacle's placement in its frame: its translation within the coordinate range, like every
/// other translation that places a body (the config checks that all of it is finite; checked
/// again here, as the config can be built in code).
fn check_placement(body: &BodyName, frame: &str, xyz: [f64; 3], rpy: [f64; 3]) -> Result<Isometry3<f64>, SceneError> {
    let not_finite = rpy.iter().find(|v| !v.is_finite()).map(|&value| ("rpy", CoordinateError::NotFinite { value }));
    let out_of_range = xyz.iter().find_map(|&v| check_coordinate(v).err()).map(|e| ("xyz", e));
    if let Some((attribute, source)) = out_of_range.or(not_finite) {
        return Err(SceneError::PlacementRange { body: body.clone(), frame: frame.to_string(), attribute, source });
    }
    Ok(kinematics::pose_from_xyz_rpy(xyz, rpy))
}

/// All collision points of `link` in the link frame: every `<collision>` element at its `origin`,
/// mesh `scale` applied, primitives as containing polyhedra. This is what the link's hull is built
/// from (tests use it to check hulls against meshes).
pub fn link_collision_points(
    model: &RobotModel,
    link: &str,
    search: &PackageSearch,
    opts: &BuildOptions,
    cache: &MeshCache,
) -> Result<BodyPoints, SceneError> {
    let body = BodyName::Link(link.to_string());
    let l = model.link(link).ok_or_else(|| {
        SceneError::Config(ConfigError::UnknownLink {
            origin: model.source.to_string(),
            field: "link".into(),
            name: link.to_string(),
            valid: model.link_names().iter().map(|s| s.to_string()).collect(),
        })
    })?;
    let base = model.base_dir();
    // A URDF string may come from the network: its relative paths stay below its base folder.
    let relative = match model.source {
        UrdfSource::File(_) => RelativePaths::MayLeaveBase,
        UrdfSource::String { .. } => RelativePaths::Confined,
    };
    let ctx = MeshContext { search, base_dir: base.as_deref(), relative, cache };
    let mut points = Vec::new();
    let mut sources = Vec::new();
    let mut error: f64 = 0.0;
    for (i, c) in l.collision.iter().enumerate() {
        let origin = check_origin(&body, i, &c.origin)?;
        let (pts, geometry, e) = geometry_points(&body, i, &c.geometry, &ctx, opts)?;
        sources.push(CollisionSource { element: i, name: c.name.clone(), origin, geometry, points: pts.len(), error: e });
        error = error.max(e);
        points.extend(pts.into_iter().map(|p| origin * p));
    }
    Ok(BodyPoints { points, sources, error })
}

/// The hull of a body's points, with the degeneracy check and optional simplification.
fn hull_of(
    body: &BodyName,
    mut pts: BodyPoints,
    opts: &BuildOptions,
) -> Result<(ConvexPolyhedron, BodyPoints, usize, usize, Option<SimplifyReport>), SceneError> {
    let collision_points = pts.points.len();
    let points = std::mem::take(&mut pts.points);
    let culled = cloud::cull_interior(points);
    let input = culled.len();
    if input > opts.limits.max_hull_points {
        return Err(SceneError::TooManyHullPoints { body: body.clone(), points: input, limit: opts.limits.max_hull_points });
    }
    let hull = convex_hull(&culled).map_err(|e| SceneError::Hull { body: body.clone(), points: input, message: e.to_string() })?;
    drop(culled);
    if hull.kind() != BodyKind::Solid && !opts.allow_degenerate {
        return Err(SceneError::Degenerate {
            body: body.clone(),
            kind: hull.kind(),
            points: collision_points,
            sources: pts.sources.iter().map(|s| s.geometry.to_string()).collect(),
        });
    }
    let (hull, simp) = match &opts.simplify {
        Some(t) => {
            let (s, r) = simplify::simplify_hull(&hull, t);
            (s, Some(r))
        }
        None => (hull, None),
    };
    Ok((hull, pts, collision_points, input, simp))
}

/// Builds the hull of one link (exposed for tools and tests).
pub fn build_link_body(
    model: &RobotModel,
    link: &str,
    search: &PackageSearch,
    opts: &BuildOptions,
    cache: &MeshCache,
) -> Result<LinkBody, SceneError> {
    let start = Instant::now();
    let body = BodyName::Link(link.to_string());
    let pts = link_collision_points(model, link, search, opts, cache)?;
    let (hull, pts, collision_points, hull_input_points, simplification) = hull_of(&body, pts, opts)?;
    let approximation_error = pts.error + simplification.as_ref().map_or(0.0, |s| s.bound);
    Ok(LinkBody {
        name: link.to_string(),
        hull,
        sources: pts.sources,
        approximation_error,
        simplification,
        hull_input_points,
        collision_points,
        build_time: start.elapsed(),
    })
}

fn shape_to_geometry(s: &ShapeConfig) -> urdf_rs::Geometry {
    match s {
        ShapeConfig::Box { size } => urdf_rs::Geometry::Box { size: urdf_rs::Vec3(*size) },
        ShapeConfig::Sphere { radius } => urdf_rs::Geometry::Sphere { radius: *radius },
        ShapeConfig::Cylinder { radius, length } => urdf_rs::Geometry::Cylinder { radius: *radius, length: *length },
        ShapeConfig::Capsule { radius, length } => urdf_rs::Geometry::Capsule { radius: *radius, length: *length },
        ShapeConfig::Mesh { filename, scale } => {
            urdf_rs::Geometry::Mesh { filename: filename.clone(), scale: scale.map(urdf_rs::Vec3) }
        }
    }
}

fn build_obstacle(
    o: &ObstacleConfig,
    cfg: &SceneConfig,
    search: &PackageSearch,
    opts: &BuildOptions,
    cache: &MeshCache,
) -> Result<ObstacleBody, SceneError> {
    let start = Instant::now();
    let body = BodyName::Obstacle(o.name.clone());
    let origin = check_placement(&body, &o.frame, o.origin.xyz, o.origin.rpy)?;
    // The config is the local user's file: its obstacle meshes may be anywhere `..` leads.
    let ctx = MeshContext { search, base_dir: cfg.base_dir.as_deref(), relative: RelativePaths::MayLeaveBase, cache };
    let (points, geometry, error) = geometry_points(&body, 0, &shape_to_geometry(&o.geometry), &ctx, opts)?;
    let source = CollisionSource { element: 0, name: None, origin: Isometry3::identity(), geometry, points: points.len(), error };
    let pts = BodyPoints { points, sources: vec![source], error };
    let (hull, mut pts, _, _, simplification) = hull_of(&body, pts, opts)?;
    let approximation_error = pts.error + simplification.as_ref().map_or(0.0, |s| s.bound);
    Ok(ObstacleBody {
        name: o.name.clone(),
        frame: o.frame.clone(),
        origin,
        hull,
        source: pts.sources.remove(0),
        approximation_error,
        simplification,
        build_time: start.elapsed(),
    })
}

/// Runs `f` over `items` on up to `threads` threads; results in item order.
fn parallel_map<T: Sync, R: Send>(items: &[T], threads: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    if threads <= 1 || items.len() <= 1 {
        return items.iter().map(&f).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.min(items.len()) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= items.len() {
                    break;
                }
                let r = f(&items[i]);
                out.lock().unwrap()[i] = Some(r);
            });
        }
    });
    out.into_inner().unwrap().into_iter().map(|r| r.expect("every item mapped")).collect()
}

impl Scene {
    /// Reads the config at `config_path`, the URDF (`urdf`, or the config's `urdf:`), the SRDF if
    /// the config names one, and builds the scene. `package://` URIs are searched in the config's
    /// `package_paths`, then (unless `use_ros_env: false`) `ROS_PACKAGE_PATH` and
    /// `AMENT_PREFIX_PATH`.
    pub fn load(urdf: Option<&Path>, config_path: &Path) -> Result<Scene, SceneError> {
        Self::load_with(urdf, config_path, &[])
    }

    /// As [`Self::load`] with extra package search folders, searched after the config's.
    pub fn load_with(urdf: Option<&Path>, config_path: &Path, extra_package_paths: &[PathBuf]) -> Result<Scene, SceneError> {
        let start = Instant::now();
        let cfg = SceneConfig::from_file(config_path)?;
        let urdf_path = match (urdf, &cfg.urdf) {
            (Some(u), _) => u.to_path_buf(),
            (None, Some(u)) => cfg.resolve_path(u),
            (None, None) => return Err(SceneError::NoUrdf { config: cfg.origin.clone() }),
        };
        let model = RobotModel::from_file(&urdf_path)?;
        Self::load_model(&model, &cfg, extra_package_paths, start)
    }

    /// As [`Self::load_with`] with the URDF given as text (e.g. from `/robot_description`);
    /// the config's `urdf:` is ignored. Relative mesh paths resolve against the config's folder.
    pub fn load_urdf_xml(xml: &str, config_path: &Path, extra_package_paths: &[PathBuf]) -> Result<Scene, SceneError> {
        let start = Instant::now();
        let cfg = SceneConfig::from_file(config_path)?;
        let model = RobotModel::from_xml(xml, config_path.parent())?;
        Self::load_model(&model, &cfg, extra_package_paths, start)
    }

    fn load_model(model: &RobotModel, cfg: &SceneConfig, extra_package_paths: &[PathBuf], start: Instant) -> Result<Scene, SceneError> {
        let mut paths: Vec<PathBuf> = cfg.package_paths.iter().map(|p| cfg.resolve_path(p)).collect();
        paths.extend(extra_package_paths.iter().cloned());
        let search = if cfg.use_ros_env { PackageSearch::with_env(paths) } else { PackageSearch::new(paths) };
        let mut scene = Self::build(model, cfg, &search)?;
        scene.report.total_time = start.elapsed();
        Ok(scene)
    }

    /// Builds the scene of `model` for `cfg` (the SRDF, if `cfg.srdf` names one, is read here),
    /// looking up `package://` URIs in `search`.
    pub fn build(model: &RobotModel, cfg: &SceneConfig, search: &PackageSearch) -> Result<Scene, SceneError> {
        let start = Instant::now();
        let disabled = match &cfg.srdf {
            Some(p) => srdf::read_srdf_file(&cfg.resolve_path(p))?,
            None => Vec::new(),
        };
        Self::build_with_srdf(model, cfg, &disabled, search).map(|mut s| {
            s.report.total_time = start.elapsed();
            s
        })
    }

    /// As [`Self::build`] with the SRDF's disabled pairs given.
    pub fn build_with_srdf(
        model: &RobotModel,
        cfg: &SceneConfig,
        disabled: &[DisabledPair],
        search: &PackageSearch,
    ) -> Result<Scene, SceneError> {
        let start = Instant::now();
        let named = pairs::resolve_pairs(model, cfg, disabled)?;
        let opts = BuildOptions::from_config(cfg);
        // A joint number that cannot place a link (NaN, infinite, beyond the coordinate range) is
        // a broken description: refused. An unsupported joint type only leaves forward kinematics
        // unavailable (TF places the links).
        let kinematics = Kinematics::new(model);
        if let Err(e) = &kinematics {
            if e.is_invalid_value() {
                return Err(SceneError::Kinematics(e.clone()));
            }
        }

        // Only what the pairs need, in URDF order.
        let mut needed_links: Vec<String> = Vec::new();
        let mut needed_obstacles: std::collections::HashSet<&str> = std::collections::HashSet::new();
        let mut link_seen: std::collections::HashSet<&str> = std::collections::HashSet::new();
        for (a, b, _) in &named.pairs {
            for n in [a, b] {
                match n {
                    pairs::NamedBody::Link(l) => {
                        if link_seen.insert(l.as_str()) {
                            needed_links.push(l.clone())
                        }
                    }
                    pairs::NamedBody::Obstacle(o) => {
                        needed_obstacles.insert(o.as_str());
                    }
                }
            }
        }
        let order: HashMap<&str, usize> = model.link_names().into_iter().enumerate().map(|(i, n)| (n, i)).collect();
        needed_links.sort_by_key(|l| order[l.as_str()]);
        let skipped_links: Vec<String> =
            model.collision_links().into_iter().filter(|l| !link_seen.contains(l)).map(String::from).collect();

        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(8);
        let cache = MeshCache::default();
        let hull_start = Instant::now();
        let link_results = parallel_map(&needed_links, threads, |l| build_link_body(model, l, search, &opts, &cache));
        let obstacle_cfgs: Vec<&ObstacleConfig> =
            cfg.obstacles.iter().filter(|o| needed_obstacles.contains(o.name.as_str())).collect();
        let obstacle_results = parallel_map(&obstacle_cfgs, threads, |o| build_obstacle(o, cfg, search, &opts, &cache));
        let hull_time = hull_start.elapsed();
        let links = link_results.into_iter().collect::<Result<Vec<_>, _>>()?;
        let obstacles = obstacle_results.into_iter().collect::<Result<Vec<_>, _>>()?;

        let link_id: HashMap<&str, usize> = links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
        let obstacle_id: HashMap<&str, usize> = obstacles.iter().enumerate().map(|(i, o)| (o.name.as_str(), i)).collect();
        let id = |n: &pairs::NamedBody| match n {
            pairs::NamedBody::Link(l) => BodyId::Link(link_id[l.as_str()]),
            pairs::NamedBody::Obstacle(o) => BodyId::Obstacle(obstacle_id[o.as_str()]),
        };
        let pairs = named.pairs.iter().map(|(a, b, o)| MonitoredPair { a: id(a), b: id(b), origin: o.clone() }).collect();
        let (mesh_files, mesh_bytes) = cache.totals();
        Ok(Scene {
            robot_name: model.name().to_string(),
            links,
            obstacles,
            pairs,
            kinematics,
            report: BuildReport {
                total_time: start.elapsed(),
                hull_time,
                threads,
                pairs: named.report,
                skipped_links,
                mesh_files,
                mesh_bytes,
            },
            tolerance: cfg.tolerance,
        })
    }

    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }
    /// Monitored links, in URDF order.
    pub fn links(&self) -> &[LinkBody] {
        &self.links
    }
    pub fn link(&self, name: &str) -> Option<&LinkBody> {
        self.links.iter().find(|l| l.name == name)
    }
    pub fn obstacles(&self) -> &[ObstacleBody] {
        &self.obstacles
    }
    pub fn obstacle(&self, name: &str) -> Option<&ObstacleBody> {
        self.obstacles.iter().find(|o| o.name == name)
    }
    pub fn pairs(&self) -> &[MonitoredPair] {
        &self.pairs
    }
    pub fn report(&self) -> &BuildReport {
        &self.report
    }
    /// The primitive approximation tolerance the scene was built with (metres).
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }
    /// Forward kinematics of the whole URDF tree, or why it is unavailable (a floating, planar or
    /// spherical joint).
    pub fn kinematics(&self) -> Result<&Kinematics, &KinematicsError> {
        self.kinematics.as_ref()
    }

    /// Hull of a body.
    pub fn hull(&self, id: BodyId) -> &ConvexPolyhedron {
        match id {
            BodyId::Link(i) => &self.links[i].hull,
            BodyId::Obstacle(i) => &self.obstacles[i].hull,
        }
    }

    /// Name of a body.
    pub fn body_name(&self, id: BodyId) -> BodyName {
        match id {
            BodyId::Link(i) => BodyName::Link(self.links[i].name.clone()),
            BodyId::Obstacle(i) => BodyName::Obstacle(self.obstacles[i].name.clone()),
        }
    }

    /// Approximation error of a body (see [`LinkBody::approximation_error`]).
    pub fn approximation_error(&self, id: BodyId) -> f64 {
        match id {
            BodyId::Link(i) => self.links[i].approximation_error,
            BodyId::Obstacle(i) => self.obstacles[i].approximation_error,
        }
    }

    /// World pose of a body given the link poses (obstacles in `world` are at their origin; those
    /// in a link frame follow the link), or the body and the frame that has no pose.
    pub fn body_pose(&self, id: BodyId, poses: &LinkPoses) -> Result<Isometry3<f64>, PoseError> {
        let missing = |frame: &str| PoseError { body: self.body_name(id), frame: frame.to_string() };
        match id {
            BodyId::Link(i) => poses.get(&self.links[i].name).copied().ok_or_else(|| missing(&self.links[i].name)),
            BodyId::Obstacle(i) => {
                let o = &self.obstacles[i];
                match poses.get(&o.frame) {
                    Some(p) => Ok(p * o.origin),
                    None if o.frame == "world" => Ok(o.origin),
                    None => Err(missing(&o.frame)),
                }
            }
        }
    }
}
