//! Writing hulls as binary STL (faces fan-triangulated) or Wavefront OBJ (polygon faces) so a
//! user can look at them next to the robot's meshes.

use std::io::{self, Write};

use crate::geometry::{BodyKind, ConvexPolyhedron};

/// Export formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    Stl,
    Obj,
}

impl ExportFormat {
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Stl => "stl",
            ExportFormat::Obj => "obj",
        }
    }
}

impl std::str::FromStr for ExportFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "stl" => Ok(ExportFormat::Stl),
            "obj" => Ok(ExportFormat::Obj),
            _ => Err(format!("unknown export format {s:?} (stl or obj)")),
        }
    }
}

/// Faces to write: all faces of a solid, one side of a flat body, nothing for a segment or point.
fn faces(h: &ConvexPolyhedron) -> Vec<u32> {
    match h.kind() {
        BodyKind::Solid => (0..h.num_faces() as u32).collect(),
        BodyKind::Polygon => vec![0, 1],
        _ => Vec::new(),
    }
}

/// Binary STL of `h` (in its own frame, metres).
pub fn write_stl(h: &ConvexPolyhedron, name: &str, mut out: impl Write) -> io::Result<()> {
    let mut tris: Vec<([f32; 3], [[f32; 3]; 3])> = Vec::new();
    for f in faces(h) {
        let n = h.plane(f).normal;
        let ids = h.face(f);
        for i in 1..ids.len().saturating_sub(1) {
            let p = |k: u32| {
                let v = h.vertex(k);
                [v.x as f32, v.y as f32, v.z as f32]
            };
            tris.push(([n.x as f32, n.y as f32, n.z as f32], [p(ids[0]), p(ids[i]), p(ids[i + 1])]));
        }
    }
    let mut header = [0u8; 80];
    let text = format!("link_distance hull {name}");
    let len = text.len().min(80);
    header[..len].copy_from_slice(&text.as_bytes()[..len]);
    out.write_all(&header)?;
    out.write_all(&(tris.len() as u32).to_le_bytes())?;
    for (n, t) in tris {
        for c in n.iter().chain(t.iter().flatten()) {
            out.write_all(&c.to_le_bytes())?;
        }
        out.write_all(&[0, 0])?;
    }
    Ok(())
}

/// Wavefront OBJ of `h` (full f64 precision, polygon faces).
pub fn write_obj(h: &ConvexPolyhedron, name: &str, mut out: impl Write) -> io::Result<()> {
    writeln!(out, "# link_distance hull: {} vertices, {} faces", h.num_vertices(), h.num_faces())?;
    writeln!(out, "o {name}")?;
    for v in h.vertices() {
        writeln!(out, "v {:?} {:?} {:?}", v.x, v.y, v.z)?;
    }
    for f in faces(h) {
        let ids: Vec<String> = h.face(f).iter().map(|&i| (i + 1).to_string()).collect();
        writeln!(out, "f {}", ids.join(" "))?;
    }
    if h.kind() == BodyKind::Segment {
        writeln!(out, "l 1 2")?;
    }
    Ok(())
}

/// Writes `h` in `format`.
pub fn write_hull(h: &ConvexPolyhedron, name: &str, format: ExportFormat, out: impl Write) -> io::Result<()> {
    match format {
        ExportFormat::Stl => write_stl(h, name, out),
        ExportFormat::Obj => write_obj(h, name, out),
    }
}

/// A file name for body `name`: characters other than letters, digits, `-`, `_` and `.` become `_`.
pub fn file_name(name: &str, format: ExportFormat) -> String {
    let clean: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    format!("{clean}.{}", format.extension())
}
