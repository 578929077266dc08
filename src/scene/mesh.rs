//! Reading collision meshes (STL binary and ASCII, COLLADA `.dae`, Wavefront `.obj`) with the
//! `mesh-loader` crate, down to the distinct vertices a hull needs.
//!
//! Only the vertices of the mesh's triangles matter for a convex hull, so a mesh is reduced to its
//! distinct vertex positions (in the mesh file's units and frame: COLLADA `<unit>` and node
//! transforms are applied by mesh-loader; `up_axis` is not, as in RViz). Materials, normals and
//! textures are ignored (an OBJ's `.mtl` is never read).
//!
//! Bounds: a file larger than [`MeshLimits::max_file_bytes`] is refused before it is read (it is
//! read with [`crate::input_file::read_bounded`]: regular files only, never more than the limit),
//! and a mesh with more than [`MeshLimits::max_vertices`] triangle corners is refused, before
//! parsing when the format states the count (binary STL), else after parsing, so time and memory
//! stay proportional to the limits (about 5 bytes of memory per byte of binary STL while parsing).
//! What the hull is then built from is bounded by [`MeshLimits::max_hull_points`] (checked by the
//! scene after the interior cull): the hull's time and memory grow faster than its input, and
//! points on a sphere are all hull vertices.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The mesh formats read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeshFormat {
    Stl,
    Collada,
    Obj,
}

impl MeshFormat {
    /// From the file extension (case-insensitive): `.stl`, `.dae`, `.obj`.
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(MeshFormat::Stl),
            "dae" => Some(MeshFormat::Collada),
            "obj" => Some(MeshFormat::Obj),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Stl => "STL",
            MeshFormat::Collada => "COLLADA",
            MeshFormat::Obj => "OBJ",
        }
    }
}

/// Size limits that bound the time and memory of reading one mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshLimits {
    /// Largest mesh file read, in bytes (default 256 MiB).
    pub max_file_bytes: u64,
    /// Largest number of triangle corners (vertices before de-duplication; default 20 million).
    pub max_vertices: usize,
    /// Largest number of distinct points (after the interior cull) one body's hull is built from
    /// (default 300 000: about 8 s and 330 MB for points that are all on the hull).
    pub max_hull_points: usize,
}

impl Default for MeshLimits {
    fn default() -> Self {
        MeshLimits { max_file_bytes: 256 << 20, max_vertices: 20_000_000, max_hull_points: 300_000 }
    }
}

/// Why a mesh file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("unsupported mesh format {extension:?} (supported: .stl, .dae, .obj)")]
    Unsupported { extension: String },
    #[error("the file is {bytes} bytes, over the limit of {limit} bytes (limits.max_file_bytes)")]
    TooLarge { bytes: u64, limit: u64 },
    #[error("the mesh has {count} vertices, over the limit of {limit} (limits.max_vertices)")]
    TooManyVertices { count: usize, limit: usize },
    #[error("{0}")]
    File(#[source] Box<crate::input_file::InputFileError>),
    #[error("cannot parse it as {format}: {message}")]
    Parse { format: &'static str, message: String },
    #[error("the mesh has no triangles (no vertices to build a hull from)")]
    Empty,
    #[error("vertex {index} (triangle {triangle} of sub-mesh {submesh}) is not finite: {value:?}")]
    NonFinite { submesh: usize, index: usize, triangle: usize, value: [f32; 3] },
}

/// A mesh reduced to its distinct vertices.
#[derive(Clone, Debug)]
pub struct MeshPoints {
    pub format: MeshFormat,
    pub file_bytes: u64,
    /// Triangles in the file (all sub-meshes).
    pub triangles: usize,
    /// Triangle corners / vertices as parsed (before de-duplication).
    pub raw_vertices: usize,
    /// Distinct vertex positions, in the file's frame and units.
    pub points: Vec<[f32; 3]>,
    /// Time to read, parse and de-duplicate.
    pub load_time: Duration,
}

/// Reads `path` (the format from its extension) and returns its distinct vertices.
pub fn load_mesh_points(path: &Path, limits: &MeshLimits) -> Result<MeshPoints, MeshError> {
    let start = Instant::now();
    let format = MeshFormat::from_path(path).ok_or_else(|| MeshError::Unsupported {
        extension: path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_else(|| "(none)".into()),
    })?;
    let bytes = crate::input_file::read_bounded(path, limits.max_file_bytes, "mesh").map_err(|e| match e {
        crate::input_file::InputFileError::TooLarge { bytes, limit, .. } => MeshError::TooLarge { bytes, limit },
        other => MeshError::File(Box::new(other)),
    })?;
    mesh_points_from_bytes(&bytes, path, format, limits, start)
}

/// Deepest element nesting accepted in a COLLADA file. Exporters write scenes a few dozen levels
/// deep; mesh-loader walks the node tree recursively, so 20 000 levels (a 582 kB file) overflowed
/// the stack.
pub const MAX_COLLADA_DEPTH: usize = 256;

/// Checks, with a streaming reader that holds no tree, what would hurt the COLLADA parser: a DTD
/// entity (roxmltree expands it: a 200 kB file can stand for gigabytes of text) and a nesting
/// deeper than [`MAX_COLLADA_DEPTH`]. A file the streaming reader finds malformed is refused too,
/// since its depth is then unknown.
fn check_collada_structure(bytes: &[u8]) -> Result<(), MeshError> {
    use quick_xml::events::Event;
    let parse = |message: String| MeshError::Parse { format: MeshFormat::Collada.name(), message };
    if let Some(at) = bytes.windows(8).position(|w| w == b"<!ENTITY") {
        return Err(parse(format!(
            "byte {at}: the DTD declares an entity (<!ENTITY ...>); COLLADA exporters do not write them, and their \
             expansion is unbounded, so the file is refused"
        )));
    }
    let mut reader = quick_xml::Reader::from_reader(bytes);
    reader.config_mut().check_end_names = false;
    let mut depth = 0usize;
    loop {
        match reader.read_event() {
            Ok(Event::Start(_)) => {
                depth += 1;
                if depth > MAX_COLLADA_DEPTH {
                    return Err(parse(format!(
                        "byte {}: elements nested more than {MAX_COLLADA_DEPTH} deep, the limit (docs/reliability.md)",
                        reader.buffer_position()
                    )));
                }
            }
            Ok(Event::End(_)) => depth = depth.saturating_sub(1),
            Ok(Event::Eof) => return Ok(()),
            Ok(_) => {}
            Err(e) => return Err(parse(format!("malformed XML at byte {}: {e}", reader.error_position()))),
        }
    }
}

/// As [`load_mesh_points`] from bytes already read (`path` only names the file).
pub fn mesh_points_from_bytes(
    bytes: &[u8],
    path: &Path,
    format: MeshFormat,
    limits: &MeshLimits,
    start: Instant,
) -> Result<MeshPoints, MeshError> {
    if bytes.len() as u64 > limits.max_file_bytes {
        return Err(MeshError::TooLarge { bytes: bytes.len() as u64, limit: limits.max_file_bytes });
    }
    // Where the file states (or a scan shows) the corner count, refuse before parsing: parsing
    // allocates per corner (a 240 MB OBJ of `f 1 2 3` lines took 2.8 GB before the count check).
    let stated_corners = match format {
        MeshFormat::Stl => check_stl_size(bytes)?.map(|triangles| triangles.saturating_mul(3)),
        MeshFormat::Obj => Some(obj_corner_count(bytes)),
        MeshFormat::Collada => {
            check_collada_structure(bytes)?;
            None
        }
    };
    if let Some(corners) = stated_corners {
        if corners > limits.max_vertices as u64 {
            return Err(MeshError::TooManyVertices { count: corners as usize, limit: limits.max_vertices });
        }
    }
    // Materials are irrelevant: never read an OBJ's .mtl (a broken one must not fail the mesh).
    let loader = mesh_loader::Loader::default().custom_reader(|_| Ok(Vec::new()));
    // A mesh file is untrusted input: should the parser panic on it, that is an error for this
    // mesh, not the end of the process.
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match format {
        MeshFormat::Stl => loader.load_stl_from_slice(bytes, path),
        MeshFormat::Collada => loader.load_collada_from_slice(bytes, path),
        MeshFormat::Obj => loader.load_obj_from_slice(bytes, path),
    }))
    .map_err(|_| MeshError::Parse {
        format: format.name(),
        message: "the mesh parser failed on this file (panicked)".into(),
    })?;
    let scene = parsed.map_err(|e| MeshError::Parse { format: format.name(), message: e.to_string() })?;
    let mut raw_vertices = 0usize;
    let mut triangles = 0usize;
    for m in &scene.meshes {
        raw_vertices += m.faces.len() * 3;
        triangles += m.faces.len();
    }
    if raw_vertices > limits.max_vertices {
        return Err(MeshError::TooManyVertices { count: raw_vertices, limit: limits.max_vertices });
    }
    let mut points: Vec<[f32; 3]> = Vec::with_capacity(raw_vertices);
    for (si, m) in scene.meshes.iter().enumerate() {
        for (ti, face) in m.faces.iter().enumerate() {
            for &vi in face {
                let Some(v) = m.vertices.get(vi as usize) else {
                    return Err(MeshError::Parse {
                        format: format.name(),
                        message: format!(
                            "triangle {ti} of sub-mesh {si} refers to vertex {vi}, but there are {}",
                            m.vertices.len()
                        ),
                    });
                };
                if !v.iter().all(|c| c.is_finite()) {
                    return Err(MeshError::NonFinite { submesh: si, index: vi as usize, triangle: ti, value: *v });
                }
                // -0.0 and 0.0 are the same point.
                points.push([v[0] + 0.0, v[1] + 0.0, v[2] + 0.0]);
            }
        }
    }
    drop(scene);
    if points.is_empty() {
        return Err(MeshError::Empty);
    }
    points.sort_unstable_by_key(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()]);
    points.dedup();
    points.shrink_to_fit();
    Ok(MeshPoints {
        format,
        file_bytes: bytes.len() as u64,
        triangles,
        raw_vertices,
        points,
        load_time: start.elapsed(),
    })
}

/// Triangle corners of an OBJ's faces, from a scan of its `f` lines (a face of `k` vertices is
/// `k - 2` triangles): no allocation, one pass over the bytes.
fn obj_corner_count(bytes: &[u8]) -> u64 {
    bytes
        .split(|&b| b == b'\n')
        .filter_map(|line| {
            let line = line.trim_ascii_start();
            let rest = line.strip_prefix(b"f")?;
            if !rest.first().is_some_and(|b| b.is_ascii_whitespace()) {
                return None;
            }
            let vertices = rest.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty()).count() as u64;
            Some(3 * vertices.saturating_sub(2))
        })
        .sum()
}

/// A binary STL's size must match its triangle count (mesh-loader reads what is there of a
/// truncated file); a file that is not binary-sized must be ASCII (`solid ...`). Returns the
/// triangle count of a binary STL.
fn check_stl_size(bytes: &[u8]) -> Result<Option<u64>, MeshError> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        if 84 + 50 * n == bytes.len() as u64 {
            return Ok(Some(n));
        }
        let head = &bytes[..bytes.len().min(512)];
        let ascii = bytes.starts_with(b"solid") && head.iter().all(|b| b.is_ascii());
        if !ascii {
            return Err(MeshError::Parse {
                format: "STL",
                message: format!(
                    "binary STL header says {n} triangles ({} bytes) but the file has {} bytes: truncated or corrupt",
                    84 + 50 * n,
                    bytes.len()
                ),
            });
        }
    }
    Ok(None)
}

/// A mesh file that was read for a link: what the report shows.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MeshFileInfo {
    pub uri: String,
    pub path: PathBuf,
    pub format: MeshFormat,
    pub file_bytes: u64,
    pub triangles: usize,
    pub distinct_vertices: usize,
    pub load_time: Duration,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_dae(text: &str) -> Result<MeshPoints, MeshError> {
        mesh_points_from_bytes(
            text.as_bytes(),
            Path::new("t.dae"),
            MeshFormat::Collada,
            &MeshLimits::default(),
            Instant::now(),
        )
    }

    const TRIANGLE_DAE: &str = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="9">0 0 0 1 0 0 0 1 0</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"##;

    #[test]
    fn a_plain_collada_file_passes_the_structure_check() {
        check_collada_structure(TRIANGLE_DAE.as_bytes()).unwrap();
        assert_eq!(load_dae(TRIANGLE_DAE).unwrap().points.len(), 3);
    }

    /// Found by the mesh fuzz target: mesh-loader walks COLLADA nodes recursively, and 20 007
    /// nested elements (582 kB) overflowed the stack and aborted the process.
    #[test]
    fn bug_collada_nested_20000_deep_overflowed_the_stack() {
        let n = 20_000;
        let deep = TRIANGLE_DAE.replace("<node>", &"<node>".repeat(n)).replace("</node>", &"</node>".repeat(n));
        let err = load_dae(&deep).expect_err("refused");
        assert!(err.to_string().contains("nested more than 256 deep"), "{err}");
        // At the limit the file is still read.
        let ok_depth = MAX_COLLADA_DEPTH - 8;
        let fine =
            TRIANGLE_DAE.replace("<node>", &"<node>".repeat(ok_depth)).replace("</node>", &"</node>".repeat(ok_depth));
        check_collada_structure(fine.as_bytes()).unwrap();
    }

    #[test]
    fn collada_entities_are_refused_before_parsing() {
        let bomb = TRIANGLE_DAE.replacen("<COLLADA", "<!DOCTYPE c [<!ENTITY a \"aaaaaaaaaa\">]>\n<COLLADA", 1);
        let err = load_dae(&bomb).expect_err("refused");
        assert!(err.to_string().contains("declares an entity"), "{err}");
    }
}
