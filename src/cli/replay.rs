//! `link_distance replay`: the command-line face of [`crate::replay::run::replay`] — progress on stderr,
//! the summary on stdout, and the optional CSV, JSON summary and plot files. Without a config the
//! scene is the URDF's defaults ([`crate::scene::SceneConfig::for_urdf`]), said on stderr.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

use crate::bag::Progress;
use crate::pipeline::output::exit_name;
use crate::pipeline::{PairOutcome, Snapshot};
use crate::scene::Scene;

use crate::replay::run::{replay, ReplayError, ReplayObserver, ReplayOptions, ReplayReport};

/// Options beyond the replay itself.
#[derive(Clone, Debug)]
pub struct ReplayCommand {
    /// URDF file; when absent, the config's `urdf:`.
    pub urdf: Option<PathBuf>,
    /// Pairs config; when absent, the defaults for `urdf` (one of the two must be given).
    pub config: Option<PathBuf>,
    pub package_paths: Vec<PathBuf>,
    pub replay: ReplayOptions,
    /// Every pair at every update as CSV.
    pub csv: Option<PathBuf>,
    /// The summary as JSON.
    pub summary_json: Option<PathBuf>,
    /// Distance-over-time plot (.svg or .png) of the `plot_pairs` closest pairs.
    pub plot: Option<PathBuf>,
    pub plot_pairs: usize,
    /// The plot's distance axis (linear, symlog, log).
    pub plot_options: crate::replay::plot::PlotOptions,
    /// No progress lines.
    pub quiet: bool,
}

/// Why the command failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayCommandError {
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Replay(#[from] ReplayError),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error(transparent)]
    Plot(#[from] crate::replay::plot::PlotError),
}

struct Observer {
    quiet: bool,
    /// Write each pair's gradient row (status, rate, one column per joint).
    rows: bool,
    csv: Option<(String, std::io::BufWriter<std::fs::File>)>,
    csv_error: Option<ReplayCommandError>,
    first_ns: Option<i64>,
}

impl ReplayObserver for Observer {
    fn progress(&mut self, p: &Progress, updates: u64) {
        if self.quiet {
            return;
        }
        let pct = p.fraction().map_or("?".to_string(), |f| format!("{:5.1}%", f * 100.0));
        let total = p.messages_total.map_or("?".to_string(), |t| t.to_string());
        eprintln!("replay: {pct}  {} / {total} messages read, {updates} updates computed", p.messages_read);
    }

    fn update(&mut self, s: &Snapshot, t: i64) {
        let first = *self.first_ns.get_or_insert(t);
        let Some((path, w)) = self.csv.as_mut() else { return };
        for r in &s.pairs {
            let row = match &r.outcome {
                PairOutcome::Computed { result: x, .. } => format!(
                    "{},{},{:.9},{},{},{:.12e},{},{},{},{},{},{},{},{},{:.12e}",
                    t,
                    (t - first) as f64 * 1e-9,
                    s.stamp_ns as f64 * 1e-9,
                    r.body_a.plain(),
                    r.body_b.plain(),
                    x.distance,
                    x.status.wire_name(),
                    exit_name(x.exit),
                    x.point_a.x,
                    x.point_a.y,
                    x.point_a.z,
                    x.point_b.x,
                    x.point_b.y,
                    x.point_b.z,
                    x.signed_distance
                ),
                other => {
                    let status = other.exit_name();
                    format!(
                        "{},{},{:.9},{},{},,{status},,,,,,,,",
                        t,
                        (t - first) as f64 * 1e-9,
                        s.stamp_ns as f64 * 1e-9,
                        r.body_a.plain(),
                        r.body_b.plain()
                    )
                }
            };
            let mut row = row;
            if self.rows {
                // status, rate, then one entry per joint (empty when the pair has no row).
                match &r.gradient {
                    Some(g) => {
                        row.push_str(&format!(",{},", g.status.name()));
                        if let Some(rate) = g.rate {
                            row.push_str(&format!("{rate:.12e}"));
                        }
                        let n = s.joints.as_ref().map_or(0, |j| j.names.len());
                        for k in 0..n {
                            row.push(',');
                            if let Some(x) = g.row.get(k) {
                                row.push_str(&format!("{x:.12e}"));
                            }
                        }
                    }
                    None => {
                        row.push_str(",,");
                        row.push_str(&",".repeat(s.joints.as_ref().map_or(0, |j| j.names.len())));
                    }
                }
            }
            row.push('\n');
            if let Err(e) = w.write_all(row.as_bytes()) {
                self.csv_error.get_or_insert(ReplayCommandError::Io { path: path.clone(), source: e });
            }
        }
    }
}

fn io(path: &str) -> impl FnOnce(std::io::Error) -> ReplayCommandError + '_ {
    move |source| ReplayCommandError::Io { path: path.to_string(), source }
}

/// Runs the command, printing the summary; returns the report.
pub fn run_replay_command(cmd: &ReplayCommand, out: &mut dyn Write) -> Result<ReplayReport, ReplayCommandError> {
    let (scene, defaults) = Scene::load_optional(cmd.urdf.as_deref(), cmd.config.as_deref(), &cmd.package_paths)?;
    // Not progress: said even with --quiet, since it is what the summary is about.
    if let Some(d) = &defaults {
        eprintln!("replay: no --config: {}", d.describe(&scene));
    }
    let scene = Arc::new(scene);
    let csv = match &cmd.csv {
        Some(p) => {
            let f = std::fs::File::create(p)
                .map_err(|source| ReplayCommandError::Io { path: p.display().to_string(), source })?;
            let mut w = std::io::BufWriter::new(f);
            let mut header =
                "log_time_ns,time_s,pose_stamp_s,body_a,body_b,distance_m,status,exit,ax,ay,az,bx,by,bz,signed_distance_m"
                    .to_string();
            if cmd.replay.settings.jacobians {
                // d(signed distance)/dq of each joint: `dd_dq_<joint>`.
                header.push_str(",jacobian_status,distance_rate_mps");
                for j in scene.kinematics().map(|k| k.joint_names().to_vec()).unwrap_or_default() {
                    header.push_str(&format!(",dd_dq_{j}"));
                }
            }
            header.push('\n');
            w.write_all(header.as_bytes())
                .map_err(|source| ReplayCommandError::Io { path: p.display().to_string(), source })?;
            Some((p.display().to_string(), w))
        }
        None => None,
    };
    let mut obs =
        Observer { quiet: cmd.quiet, rows: cmd.replay.settings.jacobians, csv, csv_error: None, first_ns: None };
    if !cmd.quiet {
        eprintln!(
            "replay: robot {:?}, {} pairs, bag {}",
            scene.robot_name(),
            scene.pairs().len(),
            cmd.replay.bag.display()
        );
    }
    let report = replay(scene.clone(), &cmd.replay, &mut obs)?;
    if let Some((p, mut w)) = obs.csv.take() {
        w.flush().map_err(|source| ReplayCommandError::Io { path: p, source })?;
    }
    if let Some(e) = obs.csv_error {
        return Err(e);
    }
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let secs = report.wall_time.as_secs_f64().max(1e-9);
    let compute = report.compute_time.as_secs_f64().max(1e-9);
    writeln!(out, "{}", report.summary.to_text(20)).map_err(io("stdout"))?;
    writeln!(
        out,
        "{} pose messages, {} updates, {} pair distances in {:.3} s ({:.0} updates/s, {:.0} pairs/s; pipeline alone {:.0} updates/s)",
        report.messages,
        report.updates,
        report.pair_evaluations,
        secs,
        report.updates as f64 / secs,
        report.pair_evaluations as f64 / secs,
        report.updates as f64 / compute
    )
    .map_err(io("stdout"))?;
    if let Some(f) = &report.output_file {
        writeln!(out, "output bag: {}", f.display()).map_err(io("stdout"))?;
    }
    if let Some(p) = &cmd.summary_json {
        let text = serde_json::to_string_pretty(&report.summary.to_json()).unwrap_or_default();
        std::fs::write(p, text).map_err(io(&p.display().to_string()))?;
        writeln!(out, "summary: {}", p.display()).map_err(io("stdout"))?;
    }
    if let Some(p) = &cmd.plot {
        let title = format!(
            "{}: closest pairs in {}",
            scene.robot_name(),
            cmd.replay.bag.file_name().map_or(String::new(), |f| f.to_string_lossy().into_owned())
        );
        crate::replay::plot::plot_closest_with(&report.summary, cmd.plot_pairs, &title, p, &cmd.plot_options)?;
        writeln!(out, "plot: {}", p.display()).map_err(io("stdout"))?;
    }
    if let Some(p) = &cmd.csv {
        writeln!(out, "csv: {}", p.display()).map_err(io("stdout"))?;
    }
    Ok(report)
}
