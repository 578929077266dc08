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
//! The first existing file wins. When none exists, the error lists every path that was tried.

use std::path::{Path, PathBuf};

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
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ResolveError {
    #[error("no such file; tried: {}", list(tried))]
    NotFound { tried: Vec<PathBuf> },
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
    pub fn with_env_values(search_paths: Vec<PathBuf>, ros_package_path: Option<&str>, ament_prefix_path: Option<&str>) -> Self {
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

    /// Resolves a URDF mesh `filename` to an existing file. `base_dir` is the URDF's folder
    /// (None for a URDF string without one).
    pub fn resolve(&self, uri: &str, base_dir: Option<&Path>) -> Result<PathBuf, ResolveError> {
        let candidates = self.candidates(uri, base_dir)?;
        for c in &candidates {
            if c.is_file() {
                return Ok(c.clone());
            }
        }
        Err(ResolveError::NotFound { tried: candidates })
    }

    /// Every path `uri` may stand for, in the order they are tried.
    pub fn candidates(&self, uri: &str, base_dir: Option<&Path>) -> Result<Vec<PathBuf>, ResolveError> {
        let uri = uri.trim();
        if let Some(rest) = uri.strip_prefix("package://") {
            // Some descriptions write `package:///pkg/...`; read it as `package://pkg/...`.
            let rest = rest.trim_start_matches('/');
            let (package, rest) = rest.split_once('/').ok_or_else(|| ResolveError::Malformed(format!("{uri:?} has no path after the package name")))?;
            if package.is_empty() || rest.is_empty() {
                return Err(ResolveError::Malformed(format!("{uri:?}: empty package name or path")));
            }
            if self.is_empty() {
                return Err(ResolveError::NoSearchPath { package: package.to_string() });
            }
            return Ok(self.package_candidates(package, rest));
        }
        if let Some(rest) = uri.strip_prefix("file://") {
            // file:///abs/path (empty host) or file://localhost/abs/path.
            let path = rest.strip_prefix("localhost").unwrap_or(rest);
            let path = percent_decode(path);
            if Path::new(&path).is_absolute() {
                return Ok(vec![PathBuf::from(path)]);
            }
            // file://relative/path is not standard; accept it as relative to the URDF.
            return relative(base_dir, &path);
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
        relative(base_dir, uri)
    }
}

fn relative(base_dir: Option<&Path>, path: &str) -> Result<Vec<PathBuf>, ResolveError> {
    match base_dir {
        Some(b) => Ok(vec![b.join(path)]),
        None => Err(ResolveError::NoBaseDir),
    }
}

/// `D` is package `pkg` itself: named `pkg`, or its `package.xml` names it.
fn is_package_dir(dir: &Path, package: &str) -> bool {
    if dir.file_name().is_some_and(|n| n == package) {
        return true;
    }
    match std::fs::read_to_string(dir.join("package.xml")) {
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
}
