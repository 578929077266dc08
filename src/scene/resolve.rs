//! Mesh URI resolution: `package://pkg/rest`, `file:///abs/path`, absolute paths and paths
//! relative to the URDF.
//!
//! `package://pkg/rest` is looked up, in this order, in
//! 1. the explicit search paths (the config's `package_paths`, then any added in code): for each
//!    folder `D`, `D/pkg/rest`, and `D/rest` when `D` itself is the package (its name is `pkg` or
//!    its `package.xml` says `<name>pkg</name>`);
//! 2. every folder of `ROS_PACKAGE_PATH` (same two forms);
//! 3. every prefix `P` of `AMENT_PREFIX_PATH`: `P/share/pkg/rest`.
//!
//! The first existing file wins. When none exists, the error lists every path that was tried;
//! when the first that exists is not a regular file (a directory, a FIFO, a device, a symbolic
//! link to one), the error says which it is.
//!
//! Confinement (a URDF can come from any DDS peer on `/robot_description`):
//! - `package://pkg/rest` stays inside the package: `pkg` must be one plain folder name (not
//!   `..`), `rest` must not be absolute (`package://pkg//etc/x`) and its `..` may not climb above
//!   the package folder. `..` that stays inside is resolved before the path is used, so a
//!   symbolic link inside the package cannot turn it into a way out.
//! - A relative path is confined the same way to its base folder when [`RelativePaths::Confined`]
//!   (a URDF given as a string: its base folder is the config's, which the sender did not choose).
//!   A URDF file or the config, written by the local user, may reach `../meshes` (a common layout).
//! - `file://` and absolute paths are taken as they are: xacro writes them
//!   (`file://$(find pkg)/...`) into descriptions that robot_state_publisher sends. They can name
//!   only regular files, which must then parse as meshes within the mesh limits.
//!
//! Symbolic links inside a package are followed (a `colcon build --symlink-install` share folder
//! is made of them).

use std::path::{Component, Path, PathBuf};

use crate::input_file::{check_regular, read_bounded_text, InputFileError};

/// How far a path relative to its base folder may reach.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RelativePaths {
    /// Only files below the base folder (`..` may not climb above it; no absolute part).
    Confined,
    /// Anywhere `..` leads (a local file's own layout, e.g. `../meshes/x.stl`).
    MayLeaveBase,
}

/// Largest `package.xml` read to learn a folder's package name (1 MiB; real ones are a few kB).
pub const MAX_PACKAGE_XML_BYTES: u64 = 1024 * 1024;

/// Where to look for `package://` URIs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PackageSearch {
    /// Explicit search folders (config `package_paths`, command line), searched first.
    pub search_paths: Vec<PathBuf>,
    /// Folders of `ROS_PACKAGE_PATH`.
    pub ros_package_path: Vec<PathBuf>,
    /// Prefixes of `AMENT_PREFIX_PATH` (their `share/` folders are searched).
    pub ament_prefix_path: Vec<PathBuf>,
}

/// Why a mesh URI could not be turned into an existing file.
#[derive(Debug, thiserror::Error)]
pub enum ResolveError {
    #[error("not found; tried: {}", list(tried))]
    NotFound { tried: Vec<PathBuf> },
    /// The first candidate that exists is not a regular file (or cannot be examined).
    #[error("{0}")]
    NotRegular(InputFileError),
    /// A `package://` or confined relative path that would leave its root.
    #[error("{uri:?} would leave {root}: {reason} (docs/reliability.md)")]
    Escapes { uri: String, root: String, reason: &'static str },
    #[error("package {package:?} not found: no search path is configured (set package_paths in the config, ROS_PACKAGE_PATH or AMENT_PREFIX_PATH)")]
    NoSearchPath { package: String },
    #[error("the path is relative but the URDF came from a string with no base folder")]
    NoBaseDir,
    #[error("unsupported URI scheme {scheme:?} (supported: package://, file://, plain paths)")]
    Scheme { scheme: String },
    #[error("malformed URI: {0}")]
    Malformed(String),
}

fn list(paths: &[PathBuf]) -> String {
    paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
}

impl ResolveError {
    /// Every path that was tried (empty when none could be formed).
    pub fn tried(&self) -> &[PathBuf] {
        match self {
            ResolveError::NotFound { tried } => tried,
            _ => &[],
        }
    }
}

fn split_path_list(v: &str) -> Vec<PathBuf> {
    std::env::split_paths(v).filter(|p| !p.as_os_str().is_empty()).collect()
}

impl PackageSearch {
    /// Explicit search paths only (no environment).
    pub fn new(search_paths: Vec<PathBuf>) -> Self {
        PackageSearch { search_paths, ..Default::default() }
    }

    /// Explicit search paths plus `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH` of this process.
    pub fn with_env(search_paths: Vec<PathBuf>) -> Self {
        Self::with_env_values(
            search_paths,
            std::env::var("ROS_PACKAGE_PATH").ok().as_deref(),
            std::env::var("AMENT_PREFIX_PATH").ok().as_deref(),
        )
    }

    /// As [`Self::with_env`] with the two variables' values given (tests, or a node that reads
    /// them elsewhere). Values are `:`-separated lists as in the environment.
    pub fn with_env_values(
        search_paths: Vec<PathBuf>,
        ros_package_path: Option<&str>,
        ament_prefix_path: Option<&str>,
    ) -> Self {
        PackageSearch {
            search_paths,
            ros_package_path: ros_package_path.map(split_path_list).unwrap_or_default(),
            ament_prefix_path: ament_prefix_path.map(split_path_list).unwrap_or_default(),
        }
    }

    /// Candidate files for `package://package/rest`, in search order.
    pub fn package_candidates(&self, package: &str, rest: &str) -> Vec<PathBuf> {
        let mut out = Vec::new();
        for dir in self.search_paths.iter().chain(&self.ros_package_path) {
            out.push(dir.join(package).join(rest));
            if is_package_dir(dir, package) {
                out.push(dir.join(rest));
            }
        }
        for prefix in &self.ament_prefix_path {
            out.push(prefix.join("share").join(package).join(rest));
        }
        out
    }

    fn is_empty(&self) -> bool {
        self.search_paths.is_empty() && self.ros_package_path.is_empty() && self.ament_prefix_path.is_empty()
    }

    /// Resolves a URDF mesh `filename` to an existing regular file. `base_dir` is the URDF's
    /// folder (None for a URDF string without one); relative paths are confined to it.
    pub fn resolve(&self, uri: &str, base_dir: Option<&Path>) -> Result<PathBuf, ResolveError> {
        self.resolve_with(uri, base_dir, RelativePaths::Confined)
    }

    /// As [`Self::resolve`], with how far relative paths may reach.
    pub fn resolve_with(
        &self,
        uri: &str,
        base_dir: Option<&Path>,
        relative: RelativePaths,
    ) -> Result<PathBuf, ResolveError> {
        let candidates = self.candidates_with(uri, base_dir, relative)?;
        for c in &candidates {
            match check_regular(c, "mesh") {
                Ok(_) => return Ok(c.clone()),
                Err(InputFileError::NotFound { .. }) => {}
                // A file where a folder was expected (`part.stl/x`): nothing there either.
                Err(InputFileError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotADirectory => {}
                Err(e) => return Err(ResolveError::NotRegular(e)),
            }
        }
        Err(ResolveError::NotFound { tried: candidates })
    }

    /// Every path `uri` may stand for, in the order they are tried (relative paths confined).
    pub fn candidates(&self, uri: &str, base_dir: Option<&Path>) -> Result<Vec<PathBuf>, ResolveError> {
        self.candidates_with(uri, base_dir, RelativePaths::Confined)
    }

    /// As [`Self::candidates`], with how far relative paths may reach.
    pub fn candidates_with(
        &self,
        uri: &str,
        base_dir: Option<&Path>,
        relative: RelativePaths,
    ) -> Result<Vec<PathBuf>, ResolveError> {
        let uri = uri.trim();
        if let Some(rest) = uri.strip_prefix("package://") {
            // Some descriptions write `package:///pkg/...`; read it as `package://pkg/...`.
            let rest = rest.trim_start_matches('/');
            let (package, rest) = rest
                .split_once('/')
                .ok_or_else(|| ResolveError::Malformed(format!("{uri:?} has no path after the package name")))?;
            if package.is_empty() || rest.is_empty() {
                return Err(ResolveError::Malformed(format!("{uri:?}: empty package name or path")));
            }
            if !matches!(Path::new(package).components().collect::<Vec<_>>()[..], [Component::Normal(_)]) {
                let root = "the package search folders".to_string();
                return Err(ResolveError::Escapes {
                    uri: uri.to_string(),
                    root,
                    reason: "the package name is not a plain folder name",
                });
            }
            let rest = confined(rest).map_err(|reason| ResolveError::Escapes {
                uri: uri.to_string(),
                root: format!("package {package:?}"),
                reason,
            })?;
            if self.is_empty() {
                return Err(ResolveError::NoSearchPath { package: package.to_string() });
            }
            return Ok(self.package_candidates(package, &rest.to_string_lossy()));
        }
        if let Some(rest) = uri.strip_prefix("file://") {
            // file:///abs/path (empty host) or file://localhost/abs/path.
            let path = rest.strip_prefix("localhost").unwrap_or(rest);
            let path = percent_decode(path);
            if Path::new(&path).is_absolute() {
                return Ok(vec![PathBuf::from(path)]);
            }
            // file://relative/path is not standard; accept it as relative to the URDF.
            return relative_to(base_dir, uri, &path, relative);
        }
        if let Some((scheme, _)) = uri.split_once("://") {
            return Err(ResolveError::Scheme { scheme: scheme.to_string() });
        }
        if uri.is_empty() {
            return Err(ResolveError::Malformed("empty filename".into()));
        }
        if Path::new(uri).is_absolute() {
            return Ok(vec![PathBuf::from(uri)]);
        }
        relative_to(base_dir, uri, uri, relative)
    }
}

fn relative_to(
    base_dir: Option<&Path>,
    uri: &str,
    path: &str,
    relative: RelativePaths,
) -> Result<Vec<PathBuf>, ResolveError> {
    let Some(base) = base_dir else { return Err(ResolveError::NoBaseDir) };
    match relative {
        RelativePaths::MayLeaveBase => Ok(vec![base.join(path)]),
        RelativePaths::Confined => {
            let root = format!("its base folder {}", base.display());
            let inside =
                confined(path).map_err(|reason| ResolveError::Escapes { uri: uri.to_string(), root, reason })?;
            Ok(vec![base.join(inside)])
        }
    }
}

/// `path` with its `.` and `..` resolved lexically, or why it would leave the folder it is
/// relative to. What comes back has only plain components, so the operating system never sees a
/// `..` (which it would take after following a symbolic link, out of the folder).
fn confined(path: &str) -> Result<PathBuf, &'static str> {
    let mut parts: Vec<&std::ffi::OsStr> = Vec::new();
    for c in Path::new(path).components() {
        match c {
            Component::Normal(p) => parts.push(p),
            Component::CurDir => {}
            Component::ParentDir => {
                if parts.pop().is_none() {
                    return Err("'..' climbs above it");
                }
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err("the path is absolute (e.g. '//' after the package name)")
            }
        }
    }
    if parts.is_empty() {
        return Err("the path names no file inside it");
    }
    Ok(parts.iter().collect())
}

/// `D` is package `pkg` itself: named `pkg`, or its `package.xml` names it.
fn is_package_dir(dir: &Path, package: &str) -> bool {
    if dir.file_name().is_some_and(|n| n == package) {
        return true;
    }
    // Bounded and regular-only: a FIFO named package.xml in a search folder must not block.
    match read_bounded_text(&dir.join("package.xml"), MAX_PACKAGE_XML_BYTES, "package.xml") {
        Ok(xml) => roxmltree::Document::parse(&xml)
            .ok()
            .and_then(|d| {
                d.root_element()
                    .children()
                    .find(|n| n.has_tag_name("name"))
                    .and_then(|n| n.text())
                    .map(|t| t.trim() == package)
            })
            .unwrap_or(false),
        Err(_) => false,
    }
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = |b: u8| (b as char).to_digit(16);
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("/a%20b/c.stl"), "/a b/c.stl");
        assert_eq!(percent_decode("/a%2"), "/a%2");
    }

    #[test]
    fn package_candidates_in_order() {
        let s = PackageSearch::with_env_values(vec!["/x".into()], Some("/r1:/r2"), Some("/p"));
        let c = s.candidates("package://pkg/meshes/a.stl", None).unwrap();
        assert_eq!(
            c,
            vec![
                PathBuf::from("/x/pkg/meshes/a.stl"),
                PathBuf::from("/r1/pkg/meshes/a.stl"),
                PathBuf::from("/r2/pkg/meshes/a.stl"),
                PathBuf::from("/p/share/pkg/meshes/a.stl")
            ]
        );
        assert_eq!(s.candidates("file:///abs/a.stl", None).unwrap(), vec![PathBuf::from("/abs/a.stl")]);
        assert_eq!(s.candidates("m/a.stl", Some(Path::new("/u"))).unwrap(), vec![PathBuf::from("/u/m/a.stl")]);
        assert!(matches!(s.candidates("m/a.stl", None), Err(ResolveError::NoBaseDir)));
        assert!(matches!(s.candidates("http://h/a.stl", None), Err(ResolveError::Scheme { .. })));
    }

    #[test]
    fn paths_stay_inside_their_roots() {
        let s = PackageSearch::new(vec!["/x".into()]);
        assert_eq!(
            s.candidates("package://pkg/urdf/../meshes/./a.stl", None).unwrap(),
            vec![PathBuf::from("/x/pkg/meshes/a.stl")]
        );
        for uri in [
            "package://pkg/../../outside/a.stl",
            "package://../outside/a.stl",
            "package://pkg//abs/a.stl",
            "package://pkg/m/..",
            "package://./m/a.stl",
        ] {
            assert!(matches!(s.candidates(uri, None), Err(ResolveError::Escapes { .. })), "{uri}");
        }
        let base = Some(Path::new("/u"));
        assert!(matches!(s.candidates("../a.stl", base), Err(ResolveError::Escapes { .. })));
        assert_eq!(s.candidates("m/../a.stl", base).unwrap(), vec![PathBuf::from("/u/a.stl")]);
        assert_eq!(
            s.candidates_with("../a.stl", base, RelativePaths::MayLeaveBase).unwrap(),
            vec![PathBuf::from("/u/../a.stl")]
        );
    }
}
