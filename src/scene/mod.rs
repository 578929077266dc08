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
pub mod kinematics;
pub mod mesh;
pub mod pairs;
pub mod primitives;
pub mod resolve;
pub mod simplify;
pub mod srdf;
pub mod urdf;
pub mod xml_limits;

mod bodies;
mod mesh_cache;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3};

use crate::geometry::{BodyKind, BoundingSphere, ConvexPolyhedron};
use crate::limits::CoordinateError;

use bodies::build_obstacle;

pub use bodies::{
    build_link_body, link_collision_points, BodyPoints, BuildOptions, CollisionSource, LinkBody, MeshContext,
    ObstacleBody, SourceGeometry,
};
pub use config::{
    ConfigError, DistanceThresholds, GroupConfig, LinkSet, ObstacleConfig, OriginConfig, PairThresholdsConfig,
    SceneConfig, ShapeConfig, SimplifyConfig,
};
pub use kinematics::{JointKind, Kinematics, KinematicsError, LinkPoses};
pub use mesh::{MeshError, MeshFileInfo, MeshFormat, MeshLimits};
pub use mesh_cache::MeshCache;
pub use pairs::{GroupReport, PairOrigin, PairsReport};
pub use primitives::PrimitiveError;
pub use resolve::{PackageSearch, RelativePaths, ResolveError};
pub use simplify::{SimplifyReport, SimplifyTarget};
pub use srdf::{DisabledPair, SrdfError};
pub use urdf::{RobotModel, UrdfError, UrdfSource};

/// A body of the scene, named for messages: `link "x"` or `obstacle "y"`. The name is shared
/// (`Arc`): every report of every update names its pair's bodies, and a clone must not allocate.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum BodyName {
    Link(std::sync::Arc<str>),
    Obstacle(std::sync::Arc<str>),
}

impl BodyName {
    /// The name without its kind (how messages and reports name a body).
    pub fn plain(&self) -> &str {
        match self {
            BodyName::Link(s) | BodyName::Obstacle(s) => s,
        }
    }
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
///
/// The causes of a mesh element's errors are boxed: those variants carry the body, element and
/// URI besides, and every `Result` of the build would otherwise be as large as the largest.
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
    #[error(
        "no robot given: pass --urdf ROBOT.urdf (without a config, every link with collision geometry is \
         monitored against every other, adjacent pairs skipped) or --config PAIRS.yaml (a pairs config \
         whose `urdf:` names the robot, e.g. config/demo_pairs.yaml), or both"
    )]
    NoRobot,
    #[error(
        "the SRDF found next to the URDF (same folder and stem, read because no config was given) is unusable: \
         {source}; fix or move it, or pass a --config that names the SRDF to use (or none)"
    )]
    SrdfBeside { path: PathBuf, source: SrdfError },
    #[error(
        "{}: no pair to monitor without a config: its {links} links with collision geometry make {candidates} \
         pairs, {adjacent} adjacent and {srdf} disabled by the SRDF; pass a --config with explicit pairs, a \
         group with skip_adjacent: false, or obstacles",
        urdf.display()
    )]
    NoDefaultPairs { urdf: PathBuf, links: usize, candidates: usize, adjacent: usize, srdf: usize },
    #[error("{body}: collision {element}: mesh {uri:?}: {reason}")]
    MeshNotFound { body: BodyName, element: usize, uri: String, tried: Vec<PathBuf>, reason: Box<ResolveError> },
    #[error("{body}: collision {element}: mesh {uri:?} ({}): {source}", path.display())]
    Mesh { body: BodyName, element: usize, uri: String, path: PathBuf, source: Box<MeshError> },
    #[error("{body}: collision {element}: mesh {uri:?} has an invalid scale {scale:?} (must be finite and non-zero)")]
    Scale { body: BodyName, element: usize, uri: String, scale: [f64; 3] },
    #[error("{body}: collision {element}: {source}")]
    Primitive { body: BodyName, element: usize, source: PrimitiveError },
    #[error("{body}: collision {element}: origin is not finite: xyz {xyz:?} rpy {rpy:?}")]
    Origin { body: BodyName, element: usize, xyz: [f64; 3], rpy: [f64; 3] },
    #[error("{body}: collision {element}: origin {attribute}: {source}")]
    OriginRange { body: BodyName, element: usize, attribute: &'static str, source: CoordinateError },
    #[error("{body}: collision {element}: mesh {uri:?} scaled by {scale:?} has vertex {vertex:?}: {source}")]
    MeshRange {
        body: BodyName,
        element: usize,
        uri: String,
        scale: [f64; 3],
        vertex: [f64; 3],
        source: Box<CoordinateError>,
    },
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

/// Index of a body of the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyId {
    Link(usize),
    Obstacle(usize),
}

/// A pair to monitor.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MonitoredPair {
    pub a: BodyId,
    pub b: BodyId,
    pub origin: PairOrigin,
    /// Its cut-off and diagnostics thresholds (docs/thresholds.md).
    pub thresholds: DistanceThresholds,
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
    /// Bounding sphere of each link's and each obstacle's hull, in its own frame.
    link_spheres: Vec<BoundingSphere>,
    obstacle_spheres: Vec<BoundingSphere>,
    kinematics: Result<Kinematics, KinematicsError>,
    report: BuildReport,
    tolerance: f64,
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

/// The `package://` search of `cfg`: its `package_paths` (resolved against its folder), then
/// `extra`, then (unless `use_ros_env: false`) `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH`.
fn package_search(cfg: &SceneConfig, extra: &[PathBuf]) -> PackageSearch {
    let mut paths: Vec<PathBuf> = cfg.package_paths.iter().map(|p| cfg.resolve_path(p)).collect();
    paths.extend(extra.iter().cloned());
    if cfg.use_ros_env {
        PackageSearch::with_env(paths)
    } else {
        PackageSearch::new(paths)
    }
}

/// What [`Scene::load_urdf_defaults`] chose, to tell the user (paths as given).
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfDefaults {
    pub urdf: PathBuf,
    /// Where an SRDF was looked for ([`config::srdf_beside`]).
    pub srdf_looked_for: PathBuf,
    /// Whether it was there (and its `disable_collisions` were applied).
    pub srdf_found: bool,
    /// The `package://` folders searched before ROS_PACKAGE_PATH and AMENT_PREFIX_PATH.
    pub package_paths: Vec<PathBuf>,
}

impl UrdfDefaults {
    /// One line saying what `scene`, built with these defaults, monitors and why: the links, the
    /// pairs, the adjacent pairs skipped, the SRDF (and the rule that found it, or where none
    /// was), the package search and the primitive tolerance.
    pub fn describe(&self, scene: &Scene) -> String {
        let group = scene.report().pairs.groups.iter().find(|g| g.name == config::DEFAULT_GROUP);
        let (links, adjacent, srdf_pairs) = group.map_or((0, 0, 0), |g| (g.links, g.removed_adjacent, g.removed_srdf));
        let srdf = if self.srdf_found {
            format!(
                "SRDF {} (found next to the URDF: same folder and stem; {srdf_pairs} pairs disabled)",
                self.srdf_looked_for.display()
            )
        } else {
            format!("no SRDF (looked for {}: same folder and stem as the URDF)", self.srdf_looked_for.display())
        };
        let folders: Vec<String> = self.package_paths.iter().map(|p| p.display().to_string()).collect();
        format!(
            "monitoring all {links} links with collision geometry of {}, {} pairs ({adjacent} adjacent pairs skipped), \
             {srdf}; package:// searched in {}, then ROS_PACKAGE_PATH and AMENT_PREFIX_PATH; primitive tolerance {} m",
            self.urdf.display(),
            scene.pairs().len(),
            folders.join(", "),
            scene.tolerance()
        )
    }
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
    pub fn load_with(
        urdf: Option<&Path>,
        config_path: &Path,
        extra_package_paths: &[PathBuf],
    ) -> Result<Scene, SceneError> {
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

    /// The scene of a URDF, a pairs config, or both: with a config, as [`Self::load_with`]
    /// (`urdf` overrides its `urdf:`); with a URDF alone, the defaults of
    /// [`SceneConfig::for_urdf`], returned with the scene so a caller can say which it used.
    /// Neither is [`SceneError::NoRobot`].
    pub fn load_optional(
        urdf: Option<&Path>,
        config_path: Option<&Path>,
        extra_package_paths: &[PathBuf],
    ) -> Result<(Scene, Option<UrdfDefaults>), SceneError> {
        match (urdf, config_path) {
            (_, Some(c)) => Ok((Self::load_with(urdf, c, extra_package_paths)?, None)),
            (Some(u), None) => {
                let (scene, defaults) = Self::load_urdf_defaults(u, extra_package_paths)?;
                Ok((scene, Some(defaults)))
            }
            (None, None) => Err(SceneError::NoRobot),
        }
    }

    /// The scene of `urdf` with the defaults of [`SceneConfig::for_urdf`] (extra package search
    /// folders after the URDF's own). Defaults that leave no pair are an error
    /// ([`SceneError::NoDefaultPairs`]): such a scene would load no body at all.
    pub fn load_urdf_defaults(
        urdf: &Path,
        extra_package_paths: &[PathBuf],
    ) -> Result<(Scene, UrdfDefaults), SceneError> {
        let start = Instant::now();
        let cfg = SceneConfig::for_urdf(urdf);
        let model = RobotModel::from_file(urdf)?;
        let disabled = match &cfg.srdf {
            Some(p) => srdf::read_srdf_file(p).map_err(|source| SceneError::SrdfBeside { path: p.clone(), source })?,
            None => Vec::new(),
        };
        let mut scene = Self::build_with_srdf(&model, &cfg, &disabled, &package_search(&cfg, extra_package_paths))?;
        if scene.pairs.is_empty() {
            // A scene of no pair loads no body: say why rather than show nothing.
            let g = scene.report.pairs.groups.first().cloned().unwrap_or_default();
            return Err(SceneError::NoDefaultPairs {
                urdf: urdf.to_path_buf(),
                links: g.links,
                candidates: g.candidates,
                adjacent: g.removed_adjacent,
                srdf: g.removed_srdf,
            });
        }
        scene.report.total_time = start.elapsed();
        let defaults = UrdfDefaults {
            urdf: urdf.to_path_buf(),
            srdf_looked_for: config::srdf_beside(urdf),
            srdf_found: cfg.srdf.is_some(),
            package_paths: cfg.package_paths.iter().chain(extra_package_paths).cloned().collect(),
        };
        Ok((scene, defaults))
    }

    /// As [`Self::load_with`] with the URDF given as text (e.g. from `/robot_description`);
    /// the config's `urdf:` is ignored. Relative mesh paths resolve against the config's folder.
    pub fn load_urdf_xml(xml: &str, config_path: &Path, extra_package_paths: &[PathBuf]) -> Result<Scene, SceneError> {
        let start = Instant::now();
        let cfg = SceneConfig::from_file(config_path)?;
        let model = RobotModel::from_xml(xml, config_path.parent())?;
        Self::load_model(&model, &cfg, extra_package_paths, start)
    }

    fn load_model(
        model: &RobotModel,
        cfg: &SceneConfig,
        extra_package_paths: &[PathBuf],
        start: Instant,
    ) -> Result<Scene, SceneError> {
        let mut scene = Self::build(model, cfg, &package_search(cfg, extra_package_paths))?;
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
        let obstacle_id: HashMap<&str, usize> =
            obstacles.iter().enumerate().map(|(i, o)| (o.name.as_str(), i)).collect();
        let id = |n: &pairs::NamedBody| match n {
            pairs::NamedBody::Link(l) => BodyId::Link(link_id[l.as_str()]),
            pairs::NamedBody::Obstacle(o) => BodyId::Obstacle(obstacle_id[o.as_str()]),
        };
        let pairs = named
            .pairs
            .iter()
            .zip(&named.thresholds)
            .map(|((a, b, o), t)| MonitoredPair { a: id(a), b: id(b), origin: o.clone(), thresholds: *t })
            .collect();
        // One bounding sphere per body, for the max_distance cut-off (a hull always has vertices).
        let sphere = |h: &ConvexPolyhedron| {
            BoundingSphere::enclosing(h.vertices())
                .unwrap_or(BoundingSphere { center: Point3::origin(), radius: f64::INFINITY })
        };
        let link_spheres = links.iter().map(|l| sphere(&l.hull)).collect();
        let obstacle_spheres = obstacles.iter().map(|o| sphere(&o.hull)).collect();
        let (mesh_files, mesh_bytes) = cache.totals();
        Ok(Scene {
            robot_name: model.name().to_string(),
            links,
            obstacles,
            pairs,
            link_spheres,
            obstacle_spheres,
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

    /// Bounding sphere of a body's hull, in the body's frame (for obstacles, the frame of the
    /// hull: the obstacle's frame placed at its origin).
    pub fn bounding_sphere(&self, id: BodyId) -> &BoundingSphere {
        match id {
            BodyId::Link(i) => &self.link_spheres[i],
            BodyId::Obstacle(i) => &self.obstacle_spheres[i],
        }
    }

    /// A proven lower bound on the distance between the hulls of `a` at `pose_a` and `b` at
    /// `pose_b` (bounding spheres; see [`BoundingSphere::lower_bound`]).
    pub fn distance_lower_bound(&self, a: BodyId, pose_a: &Isometry3<f64>, b: BodyId, pose_b: &Isometry3<f64>) -> f64 {
        self.bounding_sphere(a).lower_bound(pose_a, self.bounding_sphere(b), pose_b)
    }

    /// Name of a body.
    pub fn body_name(&self, id: BodyId) -> BodyName {
        match id {
            BodyId::Link(i) => BodyName::Link(self.links[i].name.as_str().into()),
            BodyId::Obstacle(i) => BodyName::Obstacle(self.obstacles[i].name.as_str().into()),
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
