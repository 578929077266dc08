//! Reading a URDF robot description from a file or from a string (the `/robot_description` topic
//! and the `robot_description` parameter carry the XML).
//!
//! The XML is first checked for well-formedness with roxmltree (so a malformed file gets a line
//! and column) and for left-over xacro (macros, includes, `${...}` / `$(...)` substitutions: xacro
//! is **not** expanded here, run `xacro file.urdf.xacro > file.urdf` first). urdf-rs then reads the
//! structure, and the link/joint graph is checked (unique names, joints naming existing links, one
//! parent per link, a single root, no cycles).
//!
//! Before any of this the text is held to [`URDF_LIMITS`] (size, nodes, depth, no DTD entities):
//! a description can come from any DDS peer, and the parsers behind urdf-rs recurse per level.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use crate::input_file::{read_bounded_text, InputFileError};
use crate::limits::{clip_text, shown_name};

use super::xml_limits::{XmlLimitError, URDF_LIMITS};

/// Where a robot description came from: used in every error and report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UrdfSource {
    /// A file; relative mesh paths resolve against its folder.
    File(PathBuf),
    /// A string (e.g. the `robot_description` parameter) with an optional base folder for
    /// relative mesh paths.
    String { base_dir: Option<PathBuf> },
}

impl std::fmt::Display for UrdfSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UrdfSource::File(p) => write!(f, "{}", p.display()),
            UrdfSource::String { .. } => write!(f, "<URDF string>"),
        }
    }
}

/// Why a robot description could not be read.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    #[error("cannot read {source}")]
    Read { source: InputFileError },
    /// Beyond [`URDF_LIMITS`]: refused before it is parsed.
    #[error("{origin}: refused: {source}")]
    Limit { origin: String, source: XmlLimitError },
    #[error("{origin}:{line}:{column}: malformed XML: {message}")]
    Xml { origin: String, line: u32, column: u32, message: String },
    #[error(
        "{origin}:{line}: this is a xacro file ({what}); xacro is not expanded by link_distance: \
         run `xacro <file> > robot.urdf` (or `ros2 run xacro xacro <file>`) and pass the resulting URDF"
    )]
    Xacro { origin: String, line: u32, what: String },
    #[error("{origin}: not a URDF robot description: {message}")]
    Structure { origin: String, message: String },
    #[error("{origin}: link name {:?} is used by {count} <link> elements", shown_name(name))]
    DuplicateLink { origin: String, name: String, count: usize },
    #[error("{origin}: joint {:?} is defined {count} times", shown_name(name))]
    DuplicateJoint { origin: String, name: String, count: usize },
    #[error(
        "{origin}: joint {:?} names {role} link {:?}, which is not a <link> of the robot",
        shown_name(joint),
        shown_name(link)
    )]
    JointLink { origin: String, joint: String, role: &'static str, link: String },
    #[error(
        "{origin}: link {:?} is the child of several joints ({}); a URDF is a tree",
        shown_name(link),
        clip_list(joints)
    )]
    MultipleParents { origin: String, link: String, joints: Vec<String> },
    #[error("{origin}: the robot has {count} root links ({}); a URDF tree has exactly one", clip_list(roots))]
    Roots { origin: String, count: usize, roots: Vec<String> },
    #[error("{origin}: the joints form a cycle through link {:?}", shown_name(link))]
    Cycle { origin: String, link: String },
}

/// The first 10 names of a list (each clipped), and how many more there are.
fn clip_list(names: &[String]) -> String {
    crate::limits::shown_names(names, 10)
}

/// A parsed and checked URDF.
#[derive(Clone, Debug)]
pub struct RobotModel {
    /// The description as urdf-rs reads it.
    pub robot: urdf_rs::Robot,
    pub source: UrdfSource,
    /// Root link (the one that is no joint's child).
    root: String,
}

impl RobotModel {
    /// Reads and checks a URDF file. Relative mesh paths resolve against the file's folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, UrdfError> {
        let path = path.as_ref();
        let xml =
            read_bounded_text(path, URDF_LIMITS.max_bytes, "URDF").map_err(|source| UrdfError::Read { source })?;
        Self::parse(&xml, UrdfSource::File(path.to_path_buf()))
    }

    /// Reads and checks a URDF given as a string. `base_dir` (optional) is where paths relative
    /// to the URDF resolve; without it, a relative mesh path is an error. The text is held to
    /// [`URDF_LIMITS`] like a file.
    pub fn from_xml(xml: &str, base_dir: Option<&Path>) -> Result<Self, UrdfError> {
        Self::parse(xml, UrdfSource::String { base_dir: base_dir.map(Path::to_path_buf) })
    }

    fn parse(xml: &str, source: UrdfSource) -> Result<Self, UrdfError> {
        let origin = source.to_string();
        let cut = check_xml(xml, &origin)?;
        // Visuals and materials do not matter here; leaving them out keeps a visual-only quirk
        // (e.g. `<texture/>` without a filename, which urdfdom accepts) from failing the robot.
        let mut stripped = String::with_capacity(xml.len());
        let mut at = 0;
        for r in cut {
            stripped.push_str(&xml[at..r.start]);
            at = r.end;
        }
        stripped.push_str(&xml[at..]);
        let robot = urdf_rs::read_from_string(&stripped)
            .map_err(|e| UrdfError::Structure { origin: origin.clone(), message: clip_text(&e.to_string(), 300) })?;
        let root = check_graph(&robot, &origin)?;
        Ok(RobotModel { robot, source, root })
    }

    /// Folder that paths relative to the URDF resolve against, if known.
    pub fn base_dir(&self) -> Option<PathBuf> {
        match &self.source {
            UrdfSource::File(p) => Some(p.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."))),
            UrdfSource::String { base_dir } => base_dir.clone(),
        }
    }

    pub fn name(&self) -> &str {
        &self.robot.name
    }

    /// The root link of the tree.
    pub fn root_link(&self) -> &str {
        &self.root
    }

    /// All link names in document order.
    pub fn link_names(&self) -> Vec<&str> {
        self.robot.links.iter().map(|l| l.name.as_str()).collect()
    }

    pub fn link(&self, name: &str) -> Option<&urdf_rs::Link> {
        self.robot.links.iter().find(|l| l.name == name)
    }

    pub fn has_link(&self, name: &str) -> bool {
        self.robot.links.iter().any(|l| l.name == name)
    }

    /// Links with at least one `<collision>` element (the only links that can be bodies).
    pub fn collision_links(&self) -> Vec<&str> {
        self.robot.links.iter().filter(|l| !l.collision.is_empty()).map(|l| l.name.as_str()).collect()
    }

    /// (parent link, child link) of every joint: the adjacent pairs.
    pub fn adjacent_pairs(&self) -> Vec<(&str, &str)> {
        self.robot.joints.iter().map(|j| (j.parent.link.as_str(), j.child.link.as_str())).collect()
    }
}

/// Well-formedness (with line and column) and the xacro check; returns the byte ranges of the
/// `<visual>` elements of links and the top-level `<material>` elements, in order.
fn check_xml(xml: &str, origin: &str) -> Result<Vec<std::ops::Range<usize>>, UrdfError> {
    let parsed = URDF_LIMITS.parse(xml).map_err(|source| UrdfError::Limit { origin: origin.to_string(), source })?;
    let doc = match parsed {
        Ok(d) => d,
        Err(e) => {
            let pos = e.pos();
            if let roxmltree::Error::UnknownNamespace(prefix, _) = &e {
                if prefix == "xacro" {
                    return Err(UrdfError::Xacro {
                        origin: origin.to_string(),
                        line: pos.row,
                        what: "an element with the xacro: prefix".into(),
                    });
                }
            }
            return Err(UrdfError::Xml {
                origin: origin.to_string(),
                line: pos.row,
                column: pos.col,
                message: clip_text(&e.to_string(), 300),
            });
        }
    };
    // The line is looked up only for the error: `text_pos_at` scans from the start of the text,
    // and doing it for every element made reading a large description quadratic.
    let line_of = |node: roxmltree::Node<'_, '_>| doc.text_pos_at(node.range().start).row;
    for node in doc.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name();
        let is_xacro_ns = tag.namespace().is_some_and(|ns| ns.contains("xacro"));
        if is_xacro_ns {
            return Err(UrdfError::Xacro {
                origin: origin.to_string(),
                line: line_of(node),
                what: format!("a <xacro:{}> element", shown_name(tag.name())),
            });
        }
        for attr in node.attributes() {
            let v = attr.value();
            if v.contains("${") || v.contains("$(") {
                return Err(UrdfError::Xacro {
                    origin: origin.to_string(),
                    line: line_of(node),
                    what: format!(
                        "the substitution {}=\"{}\" on <{}>",
                        shown_name(attr.name()),
                        shown_name(v),
                        shown_name(tag.name())
                    ),
                });
            }
        }
    }
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(UrdfError::Structure {
            origin: origin.to_string(),
            message: format!("the root element is <{}>, expected <robot>", shown_name(root.tag_name().name())),
        });
    }
    let mut cut = Vec::new();
    for child in root.children().filter(|n| n.is_element()) {
        match child.tag_name().name() {
            "material" => cut.push(child.range()),
            "link" => cut.extend(child.children().filter(|n| n.has_tag_name("visual")).map(|n| n.range())),
            _ => {}
        }
    }
    Ok(cut)
}

/// Checks the link/joint graph and returns the root link.
fn check_graph(robot: &urdf_rs::Robot, origin: &str) -> Result<String, UrdfError> {
    let o = || origin.to_string();
    let mut link_count: HashMap<&str, usize> = HashMap::new();
    for l in &robot.links {
        *link_count.entry(l.name.as_str()).or_default() += 1;
    }
    if let Some(l) = robot.links.iter().find(|l| link_count[l.name.as_str()] > 1) {
        return Err(UrdfError::DuplicateLink { origin: o(), name: l.name.clone(), count: link_count[l.name.as_str()] });
    }
    if robot.links.is_empty() {
        return Err(UrdfError::Structure { origin: o(), message: "the robot has no <link>".into() });
    }
    let mut joint_count: HashMap<&str, usize> = HashMap::new();
    for j in &robot.joints {
        *joint_count.entry(j.name.as_str()).or_default() += 1;
    }
    if let Some(j) = robot.joints.iter().find(|j| joint_count[j.name.as_str()] > 1) {
        return Err(UrdfError::DuplicateJoint {
            origin: o(),
            name: j.name.clone(),
            count: joint_count[j.name.as_str()],
        });
    }
    let mut parent_of: HashMap<&str, Vec<&str>> = HashMap::new();
    for j in &robot.joints {
        for (role, link) in [("parent", &j.parent.link), ("child", &j.child.link)] {
            if !link_count.contains_key(link.as_str()) {
                return Err(UrdfError::JointLink { origin: o(), joint: j.name.clone(), role, link: link.clone() });
            }
        }
        parent_of.entry(j.child.link.as_str()).or_default().push(j.name.as_str());
    }
    if let Some((link, joints)) = parent_of.iter().find(|(_, js)| js.len() > 1) {
        return Err(UrdfError::MultipleParents {
            origin: o(),
            link: link.to_string(),
            joints: joints.iter().map(|s| s.to_string()).collect(),
        });
    }
    let roots: Vec<String> =
        robot.links.iter().filter(|l| !parent_of.contains_key(l.name.as_str())).map(|l| l.name.clone()).collect();
    if roots.len() != 1 {
        // No root at all means every link has a parent: there is a cycle.
        if roots.is_empty() {
            return Err(UrdfError::Cycle { origin: o(), link: robot.links[0].name.clone() });
        }
        return Err(UrdfError::Roots { origin: o(), count: roots.len(), roots });
    }
    // Reachability from the root (a cycle detached from the root leaves links unreached).
    let mut children: HashMap<&str, Vec<&str>> = HashMap::new();
    for j in &robot.joints {
        children.entry(j.parent.link.as_str()).or_default().push(j.child.link.as_str());
    }
    let mut seen: HashSet<&str> = HashSet::new();
    let mut stack = vec![roots[0].as_str()];
    while let Some(l) = stack.pop() {
        if seen.insert(l) {
            stack.extend(children.get(l).into_iter().flatten().copied());
        }
    }
    if let Some(l) = robot.links.iter().find(|l| !seen.contains(l.name.as_str())) {
        return Err(UrdfError::Cycle { origin: o(), link: l.name.clone() });
    }
    Ok(roots[0].clone())
}
