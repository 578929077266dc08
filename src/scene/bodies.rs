//! The bodies of a scene, each one convex hull in its own frame: what a link or obstacle body
//! holds (hull, collision sources, approximation error), and how it is built from its collision
//! elements (meshes read through the [`MeshCache`], primitives as containing polyhedra, every
//! origin and vertex checked against the coordinate range).

use std::path::Path;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Vector3};

use crate::geometry::{convex_hull, BodyKind, ConvexPolyhedron};
use crate::limits::{check_coordinate, CoordinateError};

use super::config::{ConfigError, ObstacleConfig, SceneConfig, ShapeConfig};
use super::mesh::{MeshFileInfo, MeshLimits};
use super::primitives::PrimitiveError;
use super::resolve::{PackageSearch, RelativePaths};
use super::simplify::{SimplifyReport, SimplifyTarget};
use super::urdf::{RobotModel, UrdfSource};
use super::{cloud, kinematics, primitives, simplify, BodyName, MeshCache, SceneError};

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
                write!(
                    f,
                    "mesh {uri} -> {} ({}, {} triangles",
                    file.path.display(),
                    file.format.name(),
                    file.triangles
                )?;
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
            let path = ctx.search.resolve_with(filename, ctx.base_dir, ctx.relative).map_err(|reason| {
                SceneError::MeshNotFound {
                    body: body.clone(),
                    element,
                    uri: filename.clone(),
                    tried: reason.tried().to_vec(),
                    reason: Box::new(reason),
                }
            })?;
            let (m, _) = ctx.cache.get(&path, &opts.limits).map_err(|source| SceneError::Mesh {
                body: body.clone(),
                element,
                uri: filename.clone(),
                path: path.clone(),
                source: Box::new(source),
            })?;
            let s = Vector3::from(scale);
            let mut points = Vec::with_capacity(m.points.len());
            for p in &m.points {
                let v = [p[0] as f64 * s.x, p[1] as f64 * s.y, p[2] as f64 * s.z];
                if let Some(source) = v.iter().find_map(|&c| check_coordinate(c).err()) {
                    let source = Box::new(source);
                    return Err(SceneError::MeshRange {
                        body: body.clone(),
                        element,
                        uri: filename.clone(),
                        scale,
                        vertex: v,
                        source,
                    });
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
    let body = BodyName::Link(link.into());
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
        sources.push(CollisionSource {
            element: i,
            name: c.name.clone(),
            origin,
            geometry,
            points: pts.len(),
            error: e,
        });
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
        return Err(SceneError::TooManyHullPoints {
            body: body.clone(),
            points: input,
            limit: opts.limits.max_hull_points,
        });
    }
    let hull = convex_hull(&culled).map_err(|e| SceneError::Hull {
        body: body.clone(),
        points: input,
        message: e.to_string(),
    })?;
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
    let body = BodyName::Link(link.into());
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

pub(super) fn build_obstacle(
    o: &ObstacleConfig,
    cfg: &SceneConfig,
    search: &PackageSearch,
    opts: &BuildOptions,
    cache: &MeshCache,
) -> Result<ObstacleBody, SceneError> {
    let start = Instant::now();
    let body = BodyName::Obstacle(o.name.as_str().into());
    let origin = check_placement(&body, &o.frame, o.origin.xyz, o.origin.rpy)?;
    // The config is the local user's file: its obstacle meshes may be anywhere `..` leads.
    let ctx = MeshContext { search, base_dir: cfg.base_dir.as_deref(), relative: RelativePaths::MayLeaveBase, cache };
    let (points, geometry, error) = geometry_points(&body, 0, &shape_to_geometry(&o.geometry), &ctx, opts)?;
    let source = CollisionSource {
        element: 0,
        name: None,
        origin: Isometry3::identity(),
        geometry,
        points: points.len(),
        error,
    };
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
