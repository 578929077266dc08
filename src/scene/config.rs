//! The pairs config: which bodies to monitor, obstacles, and how to build hulls (YAML; see
//! `config/demo_pairs.yaml` for a commented example and the README section "Scenes").
//!
//! Paths in the file (`urdf`, `srdf`, `package_paths`, obstacle mesh files) are relative to the
//! config file's folder. Unknown keys are errors (a typo must not silently change what is
//! monitored).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::mesh::MeshLimits;

/// The whole config file.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// URDF to load when the caller gives none.
    #[serde(default)]
    pub urdf: Option<PathBuf>,
    /// MoveIt SRDF whose `<disable_collisions>` entries are removed from group pairs.
    #[serde(default)]
    pub srdf: Option<PathBuf>,
    /// Folders searched first for `package://` URIs (each holds packages, or is one).
    #[serde(default)]
    pub package_paths: Vec<PathBuf>,
    /// Also search `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH` (default true).
    #[serde(default = "yes")]
    pub use_ros_env: bool,
    /// Largest distance (metres) by which a sphere, cylinder or capsule polyhedron may reach
    /// beyond the true shape (it always contains it). Default 0.001.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Accept links whose hull is flat, a segment or a point (default false: an error, since a
    /// flat collision mesh is usually a broken export).
    #[serde(default)]
    pub allow_degenerate: bool,
    /// Conservative hull simplification (absent: hulls are exact).
    #[serde(default)]
    pub simplify: Option<SimplifyConfig>,
    /// Mesh size limits.
    #[serde(default)]
    pub limits: MeshLimits,
    /// Explicit pairs of link names.
    #[serde(default)]
    pub pairs: Vec<[String; 2]>,
    /// Link groups: all pairs of each group, minus adjacent links, minus the SRDF's
    /// `disable_collisions`, minus `exclude`.
    #[serde(default)]
    pub groups: Vec<GroupConfig>,
    /// Pairs removed from the group pairs.
    #[serde(default)]
    pub exclude: Vec<[String; 2]>,
    /// Static obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleConfig>,
    /// Distance thresholds of single pairs; each key given overrides the group's (or the
    /// obstacle's) value of that key. See docs/thresholds.md.
    #[serde(default)]
    pub pair_thresholds: Vec<PairThresholdsConfig>,
    /// Folder of the config file (set by [`SceneConfig::from_file`]); relative paths resolve
    /// against it. Not read from YAML.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
    /// Where the config came from (for messages).
    #[serde(skip)]
    pub origin: String,
}

fn yes() -> bool {
    true
}
fn default_tolerance() -> f64 {
    0.001
}

/// Conservative simplification: the simplified hull contains the exact one.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimplifyConfig {
    /// Vertex budget per link hull (at least 8).
    #[serde(default)]
    pub max_vertices: Option<usize>,
    /// Stop refining once the simplified hull reaches at most this far (metres) beyond the
    /// exact one.
    #[serde(default)]
    pub tolerance: Option<f64>,
}

/// A set of links: an explicit list or `all` (every link with collision geometry).
#[derive(Clone, Debug, PartialEq)]
pub enum LinkSet {
    All,
    List(Vec<String>),
}

impl<'de> Deserialize<'de> for LinkSet {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Word(String),
            List(Vec<String>),
        }
        match Raw::deserialize(d)? {
            Raw::Word(w) if w == "all" => Ok(LinkSet::All),
            Raw::Word(w) => {
                Err(serde::de::Error::custom(format!("expected a list of link names or the word `all`, got {w:?}")))
            }
            Raw::List(l) => Ok(LinkSet::List(l)),
        }
    }
}

/// One link group.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupConfig {
    /// Name used in reports.
    #[serde(default)]
    pub name: Option<String>,
    pub links: LinkSet,
    /// Drop pairs of links joined by a joint (default true).
    #[serde(default = "yes")]
    pub skip_adjacent: bool,
    /// Drop the SRDF's `disable_collisions` pairs (default true; needs `srdf`).
    #[serde(default = "yes")]
    pub use_srdf: bool,
    /// Cut-off (m) of the group's pairs: a pair whose proven lower bound exceeds it is not
    /// computed exactly (status FAR). Absent: always computed.
    #[serde(default)]
    pub max_distance: Option<f64>,
    /// `/diagnostics` WARN below this signed distance (m); absent: the node's `warn_distance`.
    #[serde(default)]
    pub warn_distance: Option<f64>,
    /// `/diagnostics` ERROR below this signed distance (m); absent: none.
    #[serde(default)]
    pub stop_distance: Option<f64>,
}

impl GroupConfig {
    /// The threshold keys this group sets.
    pub fn thresholds(&self) -> DistanceThresholds {
        DistanceThresholds {
            max_distance: self.max_distance,
            warn_distance: self.warn_distance,
            stop_distance: self.stop_distance,
        }
    }
}

/// Distance thresholds of a pair, in metres, each optional (docs/thresholds.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct DistanceThresholds {
    /// Not computed exactly (FAR) when a proven lower bound on the hull distance exceeds it.
    pub max_distance: Option<f64>,
    /// WARN in `/diagnostics` when the signed distance is below it.
    pub warn_distance: Option<f64>,
    /// ERROR in `/diagnostics` when the signed distance is below it.
    pub stop_distance: Option<f64>,
}

impl DistanceThresholds {
    /// `self` with every key that `over` sets replaced by its value.
    pub fn overridden_by(self, over: DistanceThresholds) -> DistanceThresholds {
        DistanceThresholds {
            max_distance: over.max_distance.or(self.max_distance),
            warn_distance: over.warn_distance.or(self.warn_distance),
            stop_distance: over.stop_distance.or(self.stop_distance),
        }
    }

    /// The first key that is wrong, and why: every value finite and >= 0, stop_distance <=
    /// warn_distance when both are given.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (key, v) in [
            ("max_distance", self.max_distance),
            ("warn_distance", self.warn_distance),
            ("stop_distance", self.stop_distance),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return Err((key, format!("must be a finite number of metres >= 0, got {v}")));
                }
            }
        }
        if let (Some(stop), Some(warn)) = (self.stop_distance, self.warn_distance) {
            if stop > warn {
                return Err((
                    "stop_distance",
                    format!("{stop} m is above warn_distance {warn} m; it must be at most that"),
                ));
            }
        }
        Ok(())
    }
}

/// Thresholds of one monitored pair (`pair_thresholds` entry).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairThresholdsConfig {
    /// The two bodies (links or obstacles), in either order; the pair must be monitored.
    pub pair: [String; 2],
    #[serde(default)]
    pub max_distance: Option<f64>,
    #[serde(default)]
    pub warn_distance: Option<f64>,
    #[serde(default)]
    pub stop_distance: Option<f64>,
}

impl PairThresholdsConfig {
    /// The threshold keys this entry sets.
    pub fn thresholds(&self) -> DistanceThresholds {
        DistanceThresholds {
            max_distance: self.max_distance,
            warn_distance: self.warn_distance,
            stop_distance: self.stop_distance,
        }
    }
}

/// `xyz` (metres) and `rpy` (radians, URDF convention).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OriginConfig {
    #[serde(default)]
    pub xyz: [f64; 3],
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// Geometry of an obstacle (same meaning as URDF's).
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeConfig {
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Capsule {
        radius: f64,
        length: f64,
    },
    Mesh {
        /// `package://`, `file://`, absolute, or relative to the config file.
        filename: String,
        scale: Option<[f64; 3]>,
    },
}

impl<'de> Deserialize<'de> for ShapeConfig {
    /// A map with exactly one key, the shape: `{box: {size: [x, y, z]}}`, `{sphere: {radius: r}}`,
    /// `{cylinder: {radius: r, length: l}}`, `{capsule: {radius: r, length: l}}`,
    /// `{mesh: {filename: f, scale: [sx, sy, sz]}}`.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct BoxRaw {
            size: [f64; 3],
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct SphereRaw {
            radius: f64,
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct RoundRaw {
            radius: f64,
            length: f64,
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct MeshRaw {
            filename: String,
            #[serde(default)]
            scale: Option<[f64; 3]>,
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Raw {
            #[serde(rename = "box")]
            box_: Option<BoxRaw>,
            sphere: Option<SphereRaw>,
            cylinder: Option<RoundRaw>,
            capsule: Option<RoundRaw>,
            mesh: Option<MeshRaw>,
        }
        let r = Raw::deserialize(d)?;
        let mut shapes = Vec::new();
        if let Some(b) = r.box_ {
            shapes.push(ShapeConfig::Box { size: b.size });
        }
        if let Some(s) = r.sphere {
            shapes.push(ShapeConfig::Sphere { radius: s.radius });
        }
        if let Some(c) = r.cylinder {
            shapes.push(ShapeConfig::Cylinder { radius: c.radius, length: c.length });
        }
        if let Some(c) = r.capsule {
            shapes.push(ShapeConfig::Capsule { radius: c.radius, length: c.length });
        }
        if let Some(m) = r.mesh {
            shapes.push(ShapeConfig::Mesh { filename: m.filename, scale: m.scale });
        }
        if shapes.len() != 1 {
            return Err(serde::de::Error::custom(format!(
                "geometry needs exactly one of box, sphere, cylinder, capsule, mesh; got {}",
                shapes.len()
            )));
        }
        Ok(shapes.pop().unwrap())
    }
}

/// A static obstacle.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleConfig {
    pub name: String,
    /// Frame the obstacle is fixed in: a URDF link, or `world` (the frame the robot's root link
    /// is placed in).
    #[serde(default = "world")]
    pub frame: String,
    #[serde(default)]
    pub origin: OriginConfig,
    pub geometry: ShapeConfig,
    /// Links it is monitored against (`all`: every link with collision geometry).
    pub against: LinkSet,
    /// Thresholds of its pairs, as a group's (docs/thresholds.md).
    #[serde(default)]
    pub max_distance: Option<f64>,
    #[serde(default)]
    pub warn_distance: Option<f64>,
    #[serde(default)]
    pub stop_distance: Option<f64>,
}

impl ObstacleConfig {
    /// The threshold keys this obstacle sets for its pairs.
    pub fn thresholds(&self) -> DistanceThresholds {
        DistanceThresholds {
            max_distance: self.max_distance,
            warn_distance: self.warn_distance,
            stop_distance: self.stop_distance,
        }
    }
}

fn world() -> String {
    "world".into()
}

/// Largest pairs config, in bytes (1 MiB; a config naming a thousand pairs is about 50 kB).
/// Beyond it the file is refused unread (`/dev/zero` once grew the process to gigabytes).
pub const MAX_CONFIG_BYTES: u64 = 1024 * 1024;

/// Deepest nesting of collections in a pairs config (its own structure is 5 levels deep: an
/// obstacle's geometry's box's size). Checked before serde_norway reads the text, because
/// libyaml's time grows with the square of the flow nesting (see [`crate::yaml::check_nesting`]).
pub const MAX_CONFIG_DEPTH: usize = 32;

/// Why a config could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {source}")]
    Read { source: crate::input_file::InputFileError },
    /// serde_norway's message carries the line and column.
    #[error("{origin}: {message}")]
    Yaml { origin: String, message: String, line: Option<usize>, column: Option<usize> },
    #[error("{origin}: {field}: unknown link {name:?}; the URDF's links are: {}", name_list(valid))]
    UnknownLink { origin: String, field: String, name: String, valid: Vec<String> },
    #[error("{origin}: {field}: link {name:?} has no <collision> geometry, so it is not a body; links with collision geometry: {}", name_list(valid))]
    NoCollision { origin: String, field: String, name: String, valid: Vec<String> },
    #[error("{origin}: {field}: a link cannot be paired with itself ({name:?})")]
    SelfPair { origin: String, field: String, name: String },
    #[error("{origin}: {field}: unknown frame {name:?}; use `world` or one of the URDF's links: {}", name_list(valid))]
    UnknownFrame { origin: String, field: String, name: String, valid: Vec<String> },
    #[error("{origin}: {field}: {message}")]
    Invalid { origin: String, field: String, message: String },
    /// A distance threshold that cannot be used; `place` names the group, obstacle or pair
    /// (`groups[0] (arm)`, `pair_thresholds[1] (forearm / table)`).
    #[error("{origin}: {place}: {key}: {message}")]
    Threshold { origin: String, place: String, key: &'static str, message: String },
    /// A `pair_thresholds` entry naming a pair that is not monitored (or named twice).
    #[error("{origin}: pair_thresholds[{index}]: {a:?} / {b:?} {message}")]
    ThresholdPair { origin: String, index: usize, a: String, b: String, message: String },
    #[error("{origin}: nothing to monitor: give `pairs`, `groups` or `obstacles`")]
    NothingToMonitor { origin: String },
}

/// The first 40 names of a list (see [`crate::limits::shown_names`]).
fn name_list(names: &[String]) -> String {
    crate::limits::shown_names(names, 40)
}

impl SceneConfig {
    /// Reads a config file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = crate::input_file::read_bounded_text(path, MAX_CONFIG_BYTES, "config file")
            .map_err(|source| ConfigError::Read { source })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
        Self::from_yaml(&text, Some(&base), &path.display().to_string())
    }

    /// Parses YAML text; `base_dir` is where relative paths resolve, `origin` names the text in
    /// messages.
    pub fn from_yaml(text: &str, base_dir: Option<&Path>, origin: &str) -> Result<Self, ConfigError> {
        let refused = |line: Option<usize>, message: String| ConfigError::Yaml {
            origin: origin.to_string(),
            message,
            line,
            column: None,
        };
        if text.len() as u64 > MAX_CONFIG_BYTES {
            return Err(refused(
                None,
                format!(
                    "{} bytes is more than the limit of {MAX_CONFIG_BYTES} bytes (docs/reliability.md)",
                    text.len()
                ),
            ));
        }
        crate::yaml::check_nesting(text, MAX_CONFIG_DEPTH)
            .map_err(|e| refused(Some(e.line), format!("line {}: {} (docs/reliability.md)", e.line, e.message)))?;
        let mut cfg: SceneConfig = serde_norway::from_str(text).map_err(|e| {
            let loc = e.location();
            ConfigError::Yaml {
                origin: origin.to_string(),
                message: e.to_string(),
                line: loc.as_ref().map(|l| l.line()),
                column: loc.as_ref().map(|l| l.column()),
            }
        })?;
        cfg.base_dir = base_dir.map(Path::to_path_buf);
        cfg.origin = origin.to_string();
        cfg.check_values()?;
        Ok(cfg)
    }

    /// `path` resolved against the config's folder.
    pub fn resolve_path(&self, path: &Path) -> PathBuf {
        match &self.base_dir {
            Some(b) if path.is_relative() => b.join(path),
            _ => path.to_path_buf(),
        }
    }

    fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> ConfigError {
        ConfigError::Invalid { origin: self.origin.clone(), field: field.into(), message: message.into() }
    }

    fn check_values(&self) -> Result<(), ConfigError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(
                self.invalid("tolerance", format!("must be a positive number of metres, got {}", self.tolerance))
            );
        }
        if let Some(s) = &self.simplify {
            if s.max_vertices.is_none() && s.tolerance.is_none() {
                return Err(self.invalid("simplify", "give max_vertices, tolerance or both"));
            }
            if let Some(v) = s.max_vertices {
                if v < 8 {
                    return Err(self.invalid("simplify.max_vertices", format!("must be at least 8, got {v}")));
                }
            }
            if let Some(t) = s.tolerance {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(self.invalid("simplify.tolerance", format!("must be a number of metres >= 0, got {t}")));
                }
            }
        }
        let mut names = std::collections::HashSet::new();
        for (i, o) in self.obstacles.iter().enumerate() {
            if o.name.is_empty() {
                return Err(self.invalid(format!("obstacles[{i}].name"), "must not be empty"));
            }
            if !names.insert(o.name.as_str()) {
                return Err(
                    self.invalid(format!("obstacles[{i}].name"), format!("obstacle name {:?} is used twice", o.name))
                );
            }
            let finite = o.origin.xyz.iter().chain(&o.origin.rpy).all(|v| v.is_finite());
            if !finite {
                return Err(self.invalid(format!("obstacles[{i}].origin"), "must be finite"));
            }
        }
        let threshold = |place: String, t: DistanceThresholds| {
            t.check().map_err(|(key, message)| ConfigError::Threshold {
                origin: self.origin.clone(),
                place,
                key,
                message,
            })
        };
        for (i, g) in self.groups.iter().enumerate() {
            let place = match &g.name {
                Some(n) => format!("groups[{i}] ({n})"),
                None => format!("groups[{i}]"),
            };
            threshold(place, g.thresholds())?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            threshold(format!("obstacles[{i}] ({})", o.name), o.thresholds())?;
        }
        for (i, p) in self.pair_thresholds.iter().enumerate() {
            threshold(format!("pair_thresholds[{i}] ({} / {})", p.pair[0], p.pair[1]), p.thresholds())?;
        }
        if self.pairs.is_empty() && self.groups.is_empty() && self.obstacles.is_empty() {
            return Err(ConfigError::NothingToMonitor { origin: self.origin.clone() });
        }
        Ok(())
    }
}

/// Name of the one group of [`SceneConfig::for_urdf`] (it appears in reports as `group all`).
pub const DEFAULT_GROUP: &str = "all";

/// Where the defaults of a bare URDF look for an SRDF: in the URDF's folder, under the URDF's
/// stem with the extension `.srdf` (`robots/x/robot.urdf` -> `robots/x/robot.srdf`). One fixed
/// place, so that which SRDF is used never depends on what else lies around; an SRDF elsewhere
/// (MoveIt's `config/ROBOT.srdf`) is named with `srdf:` in a config.
pub fn srdf_beside(urdf: &Path) -> PathBuf {
    urdf.with_extension("srdf")
}

/// The `package://` search folders of the defaults of a bare URDF: the URDF's folder (a package
/// whose `package.xml` sits next to the URDF) and its parent (a folder of packages, or the
/// package of a URDF kept in `PKG/urdf/`). ROS_PACKAGE_PATH and AMENT_PREFIX_PATH come after them.
pub fn package_paths_beside(urdf: &Path) -> Vec<PathBuf> {
    let folder = match urdf.parent() {
        Some(f) if !f.as_os_str().is_empty() => f.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let parent = match folder.parent() {
        Some(p) if !p.as_os_str().is_empty() => Some(p.to_path_buf()),
        // `robot.urdf` or `robots/robot.urdf`: the parent has no name of its own.
        Some(_) => Some(folder.join("..")),
        // The file system's root has no parent.
        None => None,
    };
    std::iter::once(folder).chain(parent).collect()
}

impl SceneConfig {
    /// The config of a URDF given alone (`hull --urdf X`, `replay --urdf X` without `--config`),
    /// and the base that `link_distance init` refines: one group `all` of every link with
    /// collision geometry, adjacent (parent-child) pairs skipped, the `disable_collisions` of the
    /// SRDF at [`srdf_beside`] if that file exists (none otherwise), `package://` searched in
    /// [`package_paths_beside`] then ROS_PACKAGE_PATH and AMENT_PREFIX_PATH, and every other key
    /// at the value a YAML config gets when it leaves the key out (tolerance 0.001 m, exact hulls,
    /// no obstacles, degenerate hulls refused, the default mesh limits). Paths are kept as given
    /// (relative ones stay relative to the working directory).
    pub fn for_urdf(urdf: &Path) -> SceneConfig {
        let srdf = srdf_beside(urdf);
        SceneConfig {
            urdf: Some(urdf.to_path_buf()),
            srdf: srdf.is_file().then_some(srdf),
            package_paths: package_paths_beside(urdf),
            use_ros_env: yes(),
            tolerance: default_tolerance(),
            allow_degenerate: false,
            simplify: None,
            limits: MeshLimits::default(),
            pairs: Vec::new(),
            groups: vec![GroupConfig {
                name: Some(DEFAULT_GROUP.to_string()),
                links: LinkSet::All,
                skip_adjacent: yes(),
                use_srdf: yes(),
                max_distance: None,
                warn_distance: None,
                stop_distance: None,
            }],
            exclude: Vec::new(),
            obstacles: Vec::new(),
            pair_thresholds: Vec::new(),
            base_dir: None,
            origin: format!("the defaults for {} (no config)", urdf.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by the config fuzz target: 64 000 nested flow mappings (256 kB) took 25 s in
    /// libyaml before serde_norway said "unknown field"; 100 000 took minutes.
    #[test]
    fn bug_config_nested_flow_mappings_took_quadratic_time() {
        let n = 100_000;
        let text = format!("{}1{}", "{a: ".repeat(n), "}".repeat(n));
        let err = SceneConfig::from_yaml(&text, None, "deep.yaml").unwrap_err().to_string();
        assert!(err.contains("nesting deeper than 32 levels") && err.contains("line 1"), "{err}");
        // Block nesting counts too; a config at the limit is parsed (and refused for its keys).
        let block: String = (0..40).map(|i| format!("{}a:\n", "  ".repeat(i))).collect();
        assert!(SceneConfig::from_yaml(&block, None, "b.yaml").unwrap_err().to_string().contains("nesting deeper"));
        let shallow = format!("{}1{}", "{a: ".repeat(MAX_CONFIG_DEPTH), "}".repeat(MAX_CONFIG_DEPTH));
        assert!(SceneConfig::from_yaml(&shallow, None, "s.yaml").unwrap_err().to_string().contains("unknown field"));
    }

    /// The defaults are the values a YAML config gets for the keys it leaves out: the serde
    /// defaults of a config that only names the group.
    #[test]
    fn urdf_defaults_match_the_yaml_defaults() {
        let d = SceneConfig::for_urdf(Path::new("no/such/robot.urdf"));
        let y = SceneConfig::from_yaml("groups: [{name: all, links: all}]", None, "y.yaml").unwrap();
        assert_eq!((d.use_ros_env, d.tolerance, d.allow_degenerate), (y.use_ros_env, y.tolerance, y.allow_degenerate));
        assert_eq!((d.simplify, d.limits), (y.simplify, y.limits));
        assert_eq!(
            (d.groups[0].skip_adjacent, d.groups[0].use_srdf),
            (y.groups[0].skip_adjacent, y.groups[0].use_srdf)
        );
        assert_eq!(d.groups[0].links, LinkSet::All);
        assert_eq!(d.srdf, None, "no SRDF exists beside no/such/robot.urdf");
        assert_eq!(d.package_paths, [PathBuf::from("no/such"), PathBuf::from("no")]);
        assert_eq!(package_paths_beside(Path::new("robot.urdf")), [PathBuf::from("."), PathBuf::from("./..")]);
        assert_eq!(package_paths_beside(Path::new("/robot.urdf")), [PathBuf::from("/")]);
        assert_eq!(srdf_beside(Path::new("a/b.urdf")), PathBuf::from("a/b.srdf"));
    }

    #[test]
    fn config_text_over_the_limit_is_refused() {
        let text = format!("# {}\n", "x".repeat(MAX_CONFIG_BYTES as usize));
        assert!(SceneConfig::from_yaml(&text, None, "big.yaml")
            .unwrap_err()
            .to_string()
            .contains("more than the limit"));
    }
}
