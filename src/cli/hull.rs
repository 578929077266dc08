//! `link_distance hull`: build the scene of a URDF and a pairs config (or of a URDF alone, with
//! the defaults of [`crate::scene::SceneConfig::for_urdf`], said on the first line), print each
//! monitored body's hull summary (vertices, faces, volume, bounding box, approximation error,
//! source files), the pairs, and optionally export the hulls as STL or OBJ files.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use super::export::{file_name, write_hull, ExportFormat};
use crate::geometry::ConvexPolyhedron;
use crate::scene::{BodyId, CollisionSource, PairOrigin, Scene, SceneError, SimplifyReport};

/// Options of the `hull` command.
#[derive(Clone, Debug)]
pub struct HullCommandOptions {
    /// URDF file; when absent, the config's `urdf:`.
    pub urdf: Option<PathBuf>,
    /// Pairs config; when absent, the defaults for `urdf` (one of the two must be given).
    pub config: Option<PathBuf>,
    /// Extra `package://` search folders (after the config's).
    pub package_paths: Vec<PathBuf>,
    /// Write one file per body here.
    pub export_dir: Option<PathBuf>,
    pub format: ExportFormat,
}

/// Why the command failed.
#[derive(Debug, thiserror::Error)]
pub enum HullCommandError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("cannot write {}: {source}", path.display())]
    Export { path: PathBuf, source: io::Error },
    #[error("cannot write the summary: {0}")]
    Output(#[from] io::Error),
}

fn ms(d: std::time::Duration) -> String {
    format!("{:.1} ms", d.as_secs_f64() * 1e3)
}

fn fmt_origin(s: &CollisionSource) -> String {
    let t = s.origin.translation.vector;
    let (r, p, y) = s.origin.rotation.euler_angles();
    if t.norm() == 0.0 && r == 0.0 && p == 0.0 && y == 0.0 {
        String::new()
    } else {
        // `+ 0.0` turns -0.0 into 0.0 for printing.
        let z = |v: f64| if v.abs() < 5e-5 { 0.0 } else { v + 0.0 };
        format!(" at xyz ({:.4} {:.4} {:.4}) rpy ({:.4} {:.4} {:.4})", z(t.x), z(t.y), z(t.z), z(r), z(p), z(y))
    }
}

fn write_hull_summary(
    out: &mut impl Write,
    h: &ConvexPolyhedron,
    error: f64,
    simplification: &Option<SimplifyReport>,
) -> io::Result<()> {
    let (lo, hi) = h.aabb();
    writeln!(
        out,
        "  {:?}, {} vertices, {} faces, volume {:.4e} m^3, error <= {:.3e} m",
        h.kind(),
        h.num_vertices(),
        h.num_faces(),
        h.volume(),
        error
    )?;
    writeln!(out, "  bbox x [{:.4}, {:.4}]  y [{:.4}, {:.4}]  z [{:.4}, {:.4}]", lo.x, hi.x, lo.y, hi.y, lo.z, hi.z)?;
    if let Some(s) = simplification {
        match &s.kept_exact {
            Some(why) => writeln!(out, "  simplification: exact hull kept ({why})")?,
            None => writeln!(
                out,
                "  simplified (conservative): {} -> {} vertices, {} -> {} faces, contains the exact hull, reaches at most {:.3e} m beyond it",
                s.vertices_before, s.vertices_after, s.faces_before, s.faces_after, s.bound
            )?,
        }
    }
    Ok(())
}

/// Prints the summary of `scene` (what `link_distance hull` shows).
pub fn print_summary(scene: &Scene, out: &mut impl Write) -> io::Result<()> {
    let r = scene.report();
    writeln!(
        out,
        "robot {:?}: {} link hulls, {} obstacles, {} monitored pairs",
        scene.robot_name(),
        scene.links().len(),
        scene.obstacles().len(),
        scene.pairs().len()
    )?;
    writeln!(
        out,
        "built in {} (meshes and hulls {} on {} threads; {} mesh files, {} bytes)",
        ms(r.total_time),
        ms(r.hull_time),
        r.threads,
        r.mesh_files,
        r.mesh_bytes
    )?;
    writeln!(
        out,
        "every body contains its collision geometry: distances never overstate the clearance and understate it by at most the two bodies' errors (primitive tolerance {} m)",
        scene.tolerance()
    )?;
    for l in scene.links() {
        writeln!(out)?;
        writeln!(out, "link {} ({} to build)", l.name, ms(l.build_time))?;
        write_hull_summary(out, &l.hull, l.approximation_error, &l.simplification)?;
        writeln!(
            out,
            "  from {} collision element(s), {} distinct points, {} given to the hull builder:",
            l.sources.len(),
            l.collision_points,
            l.hull_input_points
        )?;
        for s in &l.sources {
            let name = s.name.as_ref().map(|n| format!(" {n:?}")).unwrap_or_default();
            let err = if s.error > 0.0 { format!(", error {:.3e} m", s.error) } else { String::new() };
            writeln!(out, "    [{}]{name} {}{}{err}", s.element, s.geometry, fmt_origin(s))?;
        }
    }
    for o in scene.obstacles() {
        writeln!(out)?;
        let t = o.origin.translation.vector;
        writeln!(
            out,
            "obstacle {} in frame {} at ({:.4} {:.4} {:.4}) ({} to build)",
            o.name,
            o.frame,
            t.x,
            t.y,
            t.z,
            ms(o.build_time)
        )?;
        write_hull_summary(out, &o.hull, o.approximation_error, &o.simplification)?;
        writeln!(out, "    {}", o.source.geometry)?;
    }
    writeln!(out)?;
    let p = &r.pairs;
    let mut parts = vec![format!("{} explicit", p.explicit)];
    for g in &p.groups {
        parts.push(format!(
            "group {}: {} links, {} pairs - {} adjacent - {} SRDF - {} excluded - {} duplicates = {}",
            g.name, g.links, g.candidates, g.removed_adjacent, g.removed_srdf, g.removed_excluded, g.duplicates, g.kept
        ));
    }
    parts.push(format!("{} obstacle pairs", p.obstacle_pairs));
    writeln!(out, "pairs: {} ({})", scene.pairs().len(), parts.join("; "))?;
    let name = |id: BodyId| match id {
        BodyId::Link(i) => scene.links()[i].name.clone(),
        BodyId::Obstacle(i) => format!("obstacle {}", scene.obstacles()[i].name),
    };
    for pair in scene.pairs() {
        let why = match &pair.origin {
            PairOrigin::Explicit => "explicit".to_string(),
            PairOrigin::Group(g) => format!("group {g}"),
            PairOrigin::Obstacle => "obstacle".to_string(),
        };
        writeln!(out, "  {} -- {}  ({why})", name(pair.a), name(pair.b))?;
    }
    if !r.skipped_links.is_empty() {
        writeln!(out, "not loaded (in no pair): {}", r.skipped_links.join(", "))?;
    }
    if !p.unused_obstacles.is_empty() {
        writeln!(out, "obstacles in no pair (not loaded): {}", p.unused_obstacles.join(", "))?;
    }
    if !p.srdf_unknown.is_empty() {
        writeln!(out, "SRDF names links the URDF does not have (ignored): {}", p.srdf_unknown.join(", "))?;
    }
    match scene.kinematics() {
        Ok(k) => {
            let names = k.joint_names();
            let mut shown = names.iter().take(12).cloned().collect::<Vec<_>>().join(", ");
            if names.len() > 12 {
                shown.push_str(&format!(", ... ({} more)", names.len() - 12));
            }
            writeln!(out, "kinematics: root {}, {} independent joints: {shown}", k.root_link(), names.len())?
        }
        Err(e) => writeln!(out, "kinematics unavailable: {e}")?,
    }
    Ok(())
}

/// Writes every body's hull into `dir` (created if needed); returns the files written.
pub fn export_hulls(scene: &Scene, dir: &Path, format: ExportFormat) -> Result<Vec<PathBuf>, HullCommandError> {
    std::fs::create_dir_all(dir).map_err(|source| HullCommandError::Export { path: dir.to_path_buf(), source })?;
    let mut written = Vec::new();
    let bodies = scene
        .links()
        .iter()
        .map(|l| (l.name.clone(), &l.hull))
        .chain(scene.obstacles().iter().map(|o| (format!("obstacle_{}", o.name), &o.hull)));
    for (name, hull) in bodies {
        let path = dir.join(file_name(&name, format));
        let f =
            std::fs::File::create(&path).map_err(|source| HullCommandError::Export { path: path.clone(), source })?;
        let mut w = io::BufWriter::new(f);
        write_hull(hull, &name, format, &mut w)
            .and_then(|_| w.flush())
            .map_err(|source| HullCommandError::Export { path: path.clone(), source })?;
        written.push(path);
    }
    Ok(written)
}

/// The whole command: build, print (first, without a config, the defaults used), export.
pub fn run_hull_command(opts: &HullCommandOptions, out: &mut impl Write) -> Result<Scene, HullCommandError> {
    let (scene, defaults) = Scene::load_optional(opts.urdf.as_deref(), opts.config.as_deref(), &opts.package_paths)?;
    if let Some(d) = &defaults {
        writeln!(out, "no --config: {}", d.describe(&scene))?;
    }
    print_summary(&scene, out)?;
    if let Some(dir) = &opts.export_dir {
        let files = export_hulls(&scene, dir, opts.format)?;
        writeln!(out, "exported {} hulls ({}) to {}", files.len(), opts.format.extension(), dir.display())?;
    }
    Ok(scene)
}
