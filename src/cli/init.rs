//! `link_distance init`: a commented pairs config for a robot, from its URDF alone.
//!
//! The pairs are chosen as MoveIt's Setup Assistant chooses its allowed-collision matrix, with two
//! differences that matter to a safety monitor: a pair is dropped as "always in contact" only if
//! it is in contact in *every* sample (not 95 %), and a pair never seen close is *kept* unless
//! its distance is proven over the whole joint range (a rare configuration between samples is the
//! collision the monitor exists for). Every decision is written next to the pair, with its
//! figures, and the config is loaded back and checked against the decisions before it is written.

use std::fmt::Write as _;
use std::io::{self, IsTerminal, Write};
use std::path::{Component, Path, PathBuf};
use std::time::Instant;

use crate::scene::config::{package_paths_beside, srdf_beside, DEFAULT_GROUP};
use crate::scene::{
    srdf, BodyName, DisabledPair, PackageSearch, RobotModel, Scene, SceneConfig, SceneError, SrdfError, UrdfError,
};
use crate::survey::proof::ProofOutcome;
use crate::survey::srdf_compare::{compare_srdf, SrdfComparison, SrdfFinding};
use crate::survey::{
    survey_pairs, verdict_words, PairSurvey, Phase, SurveyError, SurveyOptions, SurveyReport, Verdict,
};

/// Options of the `init` command.
#[derive(Clone, Debug)]
pub struct InitOptions {
    pub urdf: PathBuf,
    /// SRDF to compare with (and, with `use_srdf`, to apply); default: the one the URDF-only
    /// defaults use (`scene::config::srdf_beside`) when it exists.
    pub srdf: Option<PathBuf>,
    /// Do not look for an SRDF next to the URDF.
    pub no_srdf: bool,
    /// Where the config goes; `None`: `<robot>_pairs.yaml` in the current folder; `-`: stdout.
    pub out: Option<PathBuf>,
    /// Overwrite an existing file.
    pub force: bool,
    pub package_paths: Vec<PathBuf>,
    pub survey: SurveyOptions,
    /// Also drop pairs never within `keep_below` in any sample, though not proven far.
    pub drop_far: bool,
    /// Keep pairs in contact in every sample whose contact is not proven (the Setup Assistant,
    /// and `init` by default, drop them).
    pub keep_unproven_contact: bool,
    /// Write the SRDF into the config, so its disabled pairs are dropped too.
    pub use_srdf: bool,
    /// The survey (every pair's figures and proof) as JSON.
    pub report: Option<PathBuf>,
    pub quiet: bool,
    /// The command line, for the config's header.
    pub command_line: String,
}

/// Why `init` failed.
#[derive(Debug, thiserror::Error)]
pub enum InitError {
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Survey(#[from] SurveyError),
    #[error(transparent)]
    Srdf(#[from] SrdfError),
    #[error("{} exists; pass --force to overwrite it, or --out another file", path.display())]
    Exists { path: PathBuf },
    #[error("cannot write {}: {source}", path.display())]
    Write { path: PathBuf, source: io::Error },
    #[error("every link with collision geometry failed to load; the first: {first}")]
    NoLinks { first: String },
    #[error(
        "internal error: the generated config does not monitor the pairs it was generated for \
         ({message}); please report it with the URDF"
    )]
    SelfCheck { message: String },
    #[error("cannot write the summary: {0}")]
    Output(io::Error),
}

/// What `init` did.
#[derive(Clone, Debug)]
pub struct InitOutcome {
    /// The file written (`None`: stdout).
    pub config_path: Option<PathBuf>,
    pub config_text: String,
    pub survey: SurveyReport,
    pub srdf: Option<(PathBuf, SrdfComparison)>,
    /// Links left out because their collision geometry failed to load, with the error.
    pub failed_links: Vec<(String, String)>,
    /// Pairs the config monitors.
    pub monitored: Vec<(String, String)>,
    /// Adjacent pairs of links with collision geometry (skipped).
    pub adjacent: usize,
}

/// The link a scene error is about, when it is about one link's collision geometry.
fn failed_link(e: &SceneError) -> Option<&str> {
    let body = match e {
        SceneError::MeshNotFound { body, .. }
        | SceneError::Mesh { body, .. }
        | SceneError::Scale { body, .. }
        | SceneError::Primitive { body, .. }
        | SceneError::Origin { body, .. }
        | SceneError::OriginRange { body, .. }
        | SceneError::MeshRange { body, .. }
        | SceneError::TooManyHullPoints { body, .. }
        | SceneError::Hull { body, .. }
        | SceneError::Degenerate { body, .. } => body,
        _ => return None,
    };
    match body {
        BodyName::Link(l) => Some(l),
        BodyName::Obstacle(_) => None,
    }
}

/// `target` relative to the folder `dir` when both can be made absolute (else `target` absolute).
fn relative_to(dir: &Path, target: &Path) -> PathBuf {
    let abs = |p: &Path| std::fs::canonicalize(p).ok();
    let (Some(d), Some(t)) = (abs(dir), abs(target)) else {
        return std::path::absolute(target).unwrap_or_else(|_| target.to_path_buf());
    };
    let (dc, tc): (Vec<Component>, Vec<Component>) = (d.components().collect(), t.components().collect());
    let common = dc.iter().zip(&tc).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..dc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c);
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

/// A YAML scalar for a name or path: JSON strings are YAML flow scalars, quoting whatever needs it.
fn q(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

fn m(v: f64) -> String {
    let v = v + 0.0; // -0.0 prints as 0.0
    if v.is_infinite() {
        "inf".into()
    } else if v.abs() >= 0.1 {
        format!("{v:.3} m")
    } else {
        format!("{:.1} mm", v * 1e3)
    }
}

/// The part of the config that says what to load: the same text `init` builds its scene from
/// and the file starts with, so the survey and the written config cannot disagree on it.
struct LoadSection {
    urdf: PathBuf,
    srdf: Option<PathBuf>,
    package_paths: Vec<PathBuf>,
    /// `None`: `links: all`; else the links that loaded.
    links: Option<Vec<String>>,
}

impl LoadSection {
    fn yaml(&self, failed: &[(String, String)]) -> String {
        let mut t = String::new();
        let _ =
            writeln!(t, "# URDF (paths are relative to this file's folder). Xacro is not expanded: run xacro first.");
        let _ = writeln!(t, "urdf: {}", q(&self.urdf.to_string_lossy()));
        if let Some(s) = &self.srdf {
            let _ = writeln!(t, "# Its <disable_collisions> pairs are dropped too (init --use-srdf).");
            let _ = writeln!(t, "srdf: {}", q(&s.to_string_lossy()));
        }
        let _ =
            writeln!(t, "# Folders searched for package://PKG/... URIs, then ROS_PACKAGE_PATH and AMENT_PREFIX_PATH.");
        let paths: Vec<String> = self.package_paths.iter().map(|p| q(&p.to_string_lossy())).collect();
        let _ = writeln!(t, "package_paths: [{}]", paths.join(", "));
        let _ = writeln!(t, "use_ros_env: true");
        let _ = writeln!(t, "# Primitives become polyhedra containing the true shape, at most this far (m) beyond it.");
        let _ = writeln!(t, "tolerance: 0.001");
        let _ = writeln!(t);
        let _ = writeln!(
            t,
            "# Every pair of links with collision geometry, minus pairs joined by a joint, minus `exclude`."
        );
        let _ = writeln!(t, "groups:");
        let _ = writeln!(t, "  - name: {DEFAULT_GROUP}");
        match &self.links {
            None => {
                let _ = writeln!(t, "    links: all");
            }
            Some(ls) => {
                for (l, e) in failed {
                    let _ = writeln!(t, "    # left out: {}: {}", q(l), q(e));
                }
                let names: Vec<String> = ls.iter().map(|l| q(l)).collect();
                let _ = writeln!(t, "    links: [{}]", names.join(", "));
            }
        }
        let _ = writeln!(t, "    skip_adjacent: true");
        let _ = writeln!(t, "    use_srdf: {}", self.srdf.is_some());
        t
    }
}

fn proof_words(p: &PairSurvey) -> String {
    let joints = if p.moving_joints.is_empty() { "no joint".to_string() } else { p.moving_joints.join(", ") };
    match p.proof.as_ref().map(|r| &r.outcome) {
        Some(ProofOutcome::Proven { boxes, .. }) => {
            format!("proven over the whole range of {joints} ({boxes} exact distances)")
        }
        Some(ProofOutcome::FixedRelativePose { .. }) => "proven: no joint moves this pair".into(),
        Some(ProofOutcome::BudgetExhausted { boxes }) => {
            format!("not proven: {boxes} exact distances over the range of {joints} did not settle it")
        }
        Some(ProofOutcome::Inexact { .. }) => "not proven: an evaluation was not exact".into(),
        Some(ProofOutcome::NotTried { reason }) => format!("not proven: {reason}"),
        Some(ProofOutcome::Refuted { signed_distance, .. }) => {
            format!("refuted: a configuration at {} was found", m(*signed_distance))
        }
        None => format!(
            "not proven: {} joints move this pair (proofs are tried up to --max-proof-joints)",
            p.moving_joints.len()
        ),
    }
}

/// What the config and the summary say about joints sampled over part of their motion.
fn partial_range_warnings(s: &SurveyReport) -> Vec<String> {
    let mut w = Vec::new();
    if !s.frozen_joints.is_empty() {
        w.push(format!(
            "joints {} have no range in the URDF (lower >= upper; a revolute or prismatic joint without <limit> \
             reads as [0, 0]): they were held at that one value, so every pair they move is kept and none is \
             proven. Give them their real limits and run init again.",
            s.frozen_joints.join(", ")
        ));
    }
    if !s.unbounded_joints.is_empty() {
        w.push(format!(
            "continuous joints {} drive a mimic joint whose motion does not repeat every turn (a non-integer \
             multiplier, or a prismatic mimic): they were sampled over a wider range, and every pair they move \
             is kept, none proven.",
            s.unbounded_joints.join(", ")
        ));
    }
    w
}

/// How close a pair came, in words: contact counts, or the least distance.
fn closeness(closest: f64, in_contact: usize, samples: usize) -> String {
    if in_contact > 0 {
        format!("its hulls were in contact in {in_contact}/{samples} samples")
    } else {
        format!("it came within {} (no contact in {samples} samples)", m(closest))
    }
}

/// The comment next to a pair: its verdict and the figures behind it.
fn pair_comment(p: &PairSurvey, keep_below: f64) -> String {
    let main = match p.verdict {
        Verdict::AlwaysInContact { .. } => {
            format!("always in contact: {}/{} samples; {}", p.in_contact, p.samples, proof_words(p))
        }
        Verdict::NeverWithin { proven: true } => format!(
            "never closer than {}: {}; closest of {} samples {}",
            m(keep_below),
            proof_words(p),
            p.samples,
            m(p.closest)
        ),
        Verdict::NeverWithin { proven: false } => format!(
            "closest {} in {} samples, never within {} but {}",
            m(p.closest),
            p.samples,
            m(keep_below),
            proof_words(p)
        ),
        Verdict::FixedRelativePose => {
            format!("fixed relative pose: constant distance {} (no joint moves this pair)", m(p.closest))
        }
        Verdict::Monitor if p.closest < 0.0 => {
            format!("overlapping by up to {} (in contact in {}/{} samples)", m(-p.closest), p.in_contact, p.samples)
        }
        Verdict::Monitor if p.in_contact > 0 => format!("touching in {}/{} samples", p.in_contact, p.samples),
        Verdict::Monitor => format!("closest {} in {} samples", m(p.closest), p.samples),
    };
    let default = if p.in_contact_at_default { "; in contact at the default configuration" } else { "" };
    let partial = if p.partial_range { "; kept: a joint moving it was not sampled over its whole motion" } else { "" };
    format!("{main}{default}{partial}")
}

/// Whether the generated config leaves `p` out. A pair whose joints were not sampled over their
/// whole motion is always kept: no evidence about it is complete.
fn dropped(p: &PairSurvey, opts: &InitOptions) -> bool {
    if p.partial_range {
        return false;
    }
    match p.verdict {
        Verdict::AlwaysInContact { proven: false } => !opts.keep_unproven_contact,
        Verdict::NeverWithin { proven: false } => opts.drop_far,
        v => v.dropped_by_default(),
    }
}

/// The whole config text.
fn config_text(
    load: &LoadSection,
    failed: &[(String, String)],
    survey: &SurveyReport,
    adjacent: &[(String, String)],
    opts: &InitOptions,
    srdf: Option<&(PathBuf, SrdfComparison)>,
) -> String {
    let mut t = String::new();
    let n_drop = survey.pairs.iter().filter(|p| dropped(p, opts)).count();
    let _ = writeln!(
        t,
        "# Monitored pairs of {}, generated by link_distance init {}.",
        survey.robot,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(t, "#   {}", opts.command_line);
    let _ = writeln!(
        t,
        "# {} configurations sampled uniformly within the joint limits (continuous joints over a full turn; \
         the first is the default configuration), seed {}, exact distances of the link hulls.",
        survey.samples, survey.seed
    );
    let _ = writeln!(
        t,
        "# {} pairs surveyed: {} excluded below with the reason, {} monitored; {} adjacent pairs skipped.",
        survey.pairs.len(),
        n_drop,
        survey.pairs.len() - n_drop,
        adjacent.len()
    );
    let _ = writeln!(
        t,
        "# A pair is excluded when it is in contact in every sample (its hulls overlap by construction), \
         when it is proven never closer than {} (keep_below) over the whole joint range, or when no joint \
         moves it.{}",
        m(survey.keep_below),
        if opts.drop_far { " With --drop-far, also pairs never that close in any sample." } else { "" }
    );
    for w in partial_range_warnings(survey) {
        let _ = writeln!(t, "# WARNING: {w}");
    }
    let _ = writeln!(t, "# Check the hulls: link_distance hull --config THIS_FILE. Unknown keys are errors.");
    let _ = writeln!(t);
    t.push_str(&load.yaml(failed));
    let _ = writeln!(t);
    let drops: Vec<&PairSurvey> = survey.pairs.iter().filter(|p| dropped(p, opts)).collect();
    if drops.is_empty() {
        let _ = writeln!(t, "exclude: []");
    } else {
        let _ = writeln!(t, "exclude:");
        for p in &drops {
            let _ = writeln!(t, "  - [{}, {}]   # {}", q(&p.a), q(&p.b), pair_comment(p, survey.keep_below));
        }
    }
    let _ = writeln!(t);
    let mut kept: Vec<&PairSurvey> = survey.pairs.iter().filter(|p| !dropped(p, opts)).collect();
    kept.sort_by(|a, b| a.closest.total_cmp(&b.closest));
    let _ = writeln!(t, "# Monitored ({}), closest first:", kept.len());
    for p in &kept {
        let far =
            if p.verdict == (Verdict::NeverWithin { proven: false }) { ": kept (--drop-far excludes it)" } else { "" };
        let _ = writeln!(t, "#   [{}, {}]   {}{far}", q(&p.a), q(&p.b), pair_comment(p, survey.keep_below));
    }
    if let Some((path, cmp)) = srdf {
        let _ = writeln!(t);
        let _ =
            writeln!(t, "# SRDF {}: {} disabled pairs compared with the survey.", path.display(), cmp.entries.len());
        for e in cmp.contradictions() {
            if let SrdfFinding::DisabledButClose { closest, in_contact, samples } = &e.finding {
                let _ = writeln!(
                    t,
                    "#   WARNING [{}, {}] disabled there (reason {}, line {}) but {}: a planner using that SRDF does not check it",
                    q(&e.link1), q(&e.link2), q(&e.reason), e.line, closeness(*closest, *in_contact, *samples)
                );
            }
        }
        for (a, b, v) in &cmp.dropped_not_in_srdf {
            let _ =
                writeln!(t, "#   [{}, {}] excluded here ({}), not disabled in the SRDF", q(a), q(b), verdict_words(*v));
        }
        for e in &cmp.entries {
            if let SrdfFinding::UnknownLink { link } = &e.finding {
                let _ = writeln!(t, "#   line {}: unknown link {}", e.line, q(link));
            }
        }
    }
    let _ = writeln!(t);
    let _ =
        writeln!(t, "# Static obstacles (box, sphere, cylinder, capsule or mesh) go here; see config/demo_pairs.yaml.");
    let _ = writeln!(t, "obstacles: []");
    t
}

/// Prints progress on stderr: a rewritten line on a terminal, a line per quarter otherwise.
struct Progress {
    tty: bool,
    phase: Option<Phase>,
    last_quarter: usize,
    start: Instant,
    quiet: bool,
}

impl Progress {
    fn update(&mut self, phase: Phase, done: usize, total: usize) {
        if self.quiet || total == 0 {
            return;
        }
        if self.phase != Some(phase) {
            self.phase = Some(phase);
            self.last_quarter = 0;
        }
        let (what, unit) = match phase {
            Phase::Sampling => ("sampling", "configurations"),
            Phase::Proving => ("concluding (proofs)", "pairs"),
        };
        let pct = done * 100 / total;
        let line = format!("{what}: {done}/{total} {unit} ({pct} %), {:.1} s", self.start.elapsed().as_secs_f64());
        if self.tty {
            eprint!("\r{line}");
            if done == total {
                eprintln!();
            }
        } else if pct / 25 > self.last_quarter || done == total {
            self.last_quarter = pct / 25;
            eprintln!("{line}");
        }
    }
}

/// Runs `init`: survey, config, report; prints the summary to `out`.
pub fn run_init(opts: &InitOptions, out: &mut impl Write) -> Result<InitOutcome, InitError> {
    let model = RobotModel::from_file(&opts.urdf)?;
    let srdf_path = match (&opts.srdf, opts.no_srdf) {
        (Some(p), _) => Some(p.clone()),
        (None, false) => Some(srdf_beside(&opts.urdf)).filter(|p| p.is_file()),
        (None, true) => None,
    };
    let disabled: Vec<DisabledPair> = match &srdf_path {
        Some(p) => srdf::read_srdf_file(p)?,
        None => Vec::new(),
    };
    let (out_path, out_dir) = match &opts.out {
        Some(p) if p.as_os_str() == "-" => (None, std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))),
        Some(p) => {
            (Some(p.clone()), p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf())
        }
        None => {
            let p = PathBuf::from(format!("{}_pairs.yaml", model.name()));
            (Some(p), PathBuf::from("."))
        }
    };
    if let Some(p) = &out_path {
        if p.exists() && !opts.force {
            return Err(InitError::Exists { path: p.clone() });
        }
        if !out_dir.is_dir() {
            std::fs::create_dir_all(&out_dir).map_err(|source| InitError::Write { path: out_dir.clone(), source })?;
        }
    }
    let mut package_paths = package_paths_beside(&opts.urdf);
    package_paths.extend(opts.package_paths.iter().cloned());
    let mut load = LoadSection {
        urdf: relative_to(&out_dir, &opts.urdf),
        srdf: srdf_path.as_ref().filter(|_| opts.use_srdf).map(|p| relative_to(&out_dir, p)),
        package_paths: package_paths.iter().map(|p| relative_to(&out_dir, p)).collect(),
        links: None,
    };

    // The scene of every link with collision geometry; a link whose geometry fails is left out
    // (named in the config), and the others go on.
    let mut failed: Vec<(String, String)> = Vec::new();
    let collision_links: Vec<String> = model.collision_links().into_iter().map(String::from).collect();
    let scene = loop {
        let text = load.yaml(&failed);
        let mut cfg = SceneConfig::from_yaml(&text, Some(&out_dir), "init's scene")
            .map_err(|e| InitError::SelfCheck { message: e.to_string() })?;
        // The survey measures every candidate; the SRDF is compared, not applied, here.
        cfg.srdf = None;
        for g in &mut cfg.groups {
            g.use_srdf = false;
        }
        let search = PackageSearch::with_env(cfg.package_paths.iter().map(|p| cfg.resolve_path(p)).collect());
        match Scene::build(&model, &cfg, &search) {
            Ok(s) => break s,
            Err(e) => match failed_link(&e) {
                // A mesh that is not found is a search-path problem that usually hits every link
                // (a missing --package-path): a config of the links that happen to load would
                // mislead, so it is an error. A broken mesh or shape leaves its link out.
                Some(l) if !matches!(e, SceneError::MeshNotFound { .. }) && !failed.iter().any(|(f, _)| f == l) => {
                    if !opts.quiet {
                        eprintln!("warning: link {l:?} left out: {e}");
                    }
                    failed.push((l.to_string(), crate::limits::clip_text(&e.to_string(), 300)));
                    let left: Vec<String> =
                        collision_links.iter().filter(|c| !failed.iter().any(|(f, _)| f == *c)).cloned().collect();
                    if left.len() < 2 {
                        return Err(InitError::NoLinks { first: failed[0].1.clone() });
                    }
                    load.links = Some(left);
                }
                _ => return Err(e.into()),
            },
        }
    };
    let adjacent: Vec<(String, String)> = {
        let loaded: std::collections::HashSet<&str> = scene.links().iter().map(|l| l.name.as_str()).collect();
        model
            .adjacent_pairs()
            .into_iter()
            .filter(|(a, b)| loaded.contains(a) && loaded.contains(b))
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    };
    if !opts.quiet {
        eprintln!(
            "init: {} ({} joints): {} links with collision geometry, {} pairs to survey ({} adjacent skipped); \
             {} samples on {} threads",
            model.name(),
            scene.kinematics().map(|k| k.joint_names().len()).unwrap_or(0),
            scene.links().len(),
            scene.pairs().len(),
            adjacent.len(),
            opts.survey.samples,
            opts.survey.threads
        );
    }
    let mut progress = Progress {
        tty: io::stderr().is_terminal(),
        phase: None,
        last_quarter: 0,
        start: Instant::now(),
        quiet: opts.quiet,
    };
    let start = Instant::now();
    let survey = survey_pairs(&scene, &opts.survey, |ph, d, t| progress.update(ph, d, t))?;
    let elapsed = start.elapsed();

    let srdf_cmp = srdf_path.as_ref().map(|p| {
        let links = model.link_names();
        let coll: Vec<&str> = scene.links().iter().map(|l| l.name.as_str()).collect();
        let adj: Vec<(&str, &str)> = adjacent.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        (p.clone(), compare_srdf(&disabled, &survey.pairs, &links, &coll, &adj))
    });
    let text = config_text(&load, &failed, &survey, &adjacent, opts, srdf_cmp.as_ref());

    // Load the text back exactly as `hull`, `replay` and the node will, and check it monitors
    // exactly the pairs decided above.
    let cfg = SceneConfig::from_yaml(&text, Some(&out_dir), "the generated config")
        .map_err(|e| InitError::SelfCheck { message: e.to_string() })?;
    let applied: &[DisabledPair] = if opts.use_srdf { &disabled } else { &[] };
    let resolved = crate::scene::pairs::resolve_pairs(&model, &cfg, applied)
        .map_err(|e| InitError::SelfCheck { message: e.to_string() })?;
    let key = |a: &str, b: &str| if a <= b { (a.to_string(), b.to_string()) } else { (b.to_string(), a.to_string()) };
    let name = |n: &crate::scene::pairs::NamedBody| match n {
        crate::scene::pairs::NamedBody::Link(l) => l.clone(),
        crate::scene::pairs::NamedBody::Obstacle(o) => format!("obstacle {o}"),
    };
    let mut got: Vec<(String, String)> = resolved.pairs.iter().map(|(a, b, _)| key(&name(a), &name(b))).collect();
    let srdf_keys: std::collections::HashSet<(String, String)> =
        applied.iter().map(|d| key(&d.link1, &d.link2)).collect();
    let monitored: Vec<(String, String)> = survey
        .pairs
        .iter()
        .filter(|p| !dropped(p, opts) && !srdf_keys.contains(&key(&p.a, &p.b)))
        .map(|p| (p.a.clone(), p.b.clone()))
        .collect();
    let mut want: Vec<(String, String)> = monitored.iter().map(|(a, b)| key(a, b)).collect();
    got.sort();
    want.sort();
    if got != want {
        let first = got.iter().zip(&want).find(|(g, w)| g != w);
        return Err(InitError::SelfCheck {
            message: format!("{} pairs resolved, {} decided; first difference {first:?}", got.len(), want.len()),
        });
    }

    match &out_path {
        Some(p) => std::fs::write(p, &text).map_err(|source| InitError::Write { path: p.clone(), source })?,
        None => out.write_all(text.as_bytes()).map_err(InitError::Output)?,
    }
    if let Some(r) = &opts.report {
        let json = serde_json::json!({
            "survey": &survey,
            "srdf": srdf_cmp.as_ref().map(|(p, c)| serde_json::json!({"path": p, "comparison": c})),
            "failed_links": &failed,
            "adjacent": &adjacent,
            "monitored": &monitored,
        });
        let body = serde_json::to_string_pretty(&json).expect("the report serialises");
        std::fs::write(r, body + "\n").map_err(|source| InitError::Write { path: r.clone(), source })?;
    }
    let outcome = InitOutcome {
        config_path: out_path,
        config_text: text,
        survey,
        srdf: srdf_cmp,
        failed_links: failed,
        monitored,
        adjacent: adjacent.len(),
    };
    if outcome.config_path.is_some() {
        print_summary(&outcome, opts, elapsed, out).map_err(InitError::Output)?;
    } else if !opts.quiet {
        print_summary(&outcome, opts, elapsed, &mut io::stderr().lock()).map_err(InitError::Output)?;
    }
    Ok(outcome)
}

fn print_summary(
    o: &InitOutcome,
    opts: &InitOptions,
    elapsed: std::time::Duration,
    out: &mut impl Write,
) -> io::Result<()> {
    let s = &o.survey;
    let count = |f: &dyn Fn(&PairSurvey) -> bool| s.pairs.iter().filter(|p| f(p)).count();
    writeln!(
        out,
        "{}: {} pairs surveyed at {} configurations (seed {}) in {:.1} s; {} adjacent pairs skipped",
        s.robot,
        s.pairs.len(),
        s.samples,
        s.seed,
        elapsed.as_secs_f64(),
        o.adjacent
    )?;
    let always_p = count(&|p| p.verdict == Verdict::AlwaysInContact { proven: true });
    let always_s = count(&|p| p.verdict == Verdict::AlwaysInContact { proven: false });
    let far_p = count(&|p| p.verdict == Verdict::NeverWithin { proven: true });
    let far_s = count(&|p| p.verdict == Verdict::NeverWithin { proven: false });
    let fixed = count(&|p| p.verdict == Verdict::FixedRelativePose);
    writeln!(out, "  monitored: {}", o.monitored.len())?;
    writeln!(
        out,
        "  excluded, always in contact: {} ({always_p} proven, {always_s} in every sample)",
        always_p + always_s
    )?;
    writeln!(out, "  excluded, proven never closer than {}: {far_p}", m(s.keep_below))?;
    writeln!(
        out,
        "  never closer than {} in any sample, not proven: {far_s} ({})",
        m(s.keep_below),
        if opts.drop_far { "excluded: --drop-far" } else { "kept; --drop-far excludes them" }
    )?;
    writeln!(out, "  excluded, fixed relative pose: {fixed}")?;
    for w in partial_range_warnings(s) {
        writeln!(out, "WARNING: {w}")?;
    }
    if far_s > 0 && !opts.drop_far {
        writeln!(
            out,
            "  hint: the {far_s} pairs never closer than {} in any sample are kept; --drop-far excludes them, \
             --keep-below sets the distance that matters",
            m(s.keep_below)
        )?;
    }
    for (l, e) in &o.failed_links {
        writeln!(out, "  link {l:?} left out: {e}")?;
    }
    if let Some((p, cmp)) = &o.srdf {
        let close: Vec<_> = cmp.contradictions().collect();
        writeln!(
            out,
            "SRDF {}: {} disabled pairs; {} came within {} in the survey{}",
            p.display(),
            cmp.entries.len(),
            close.len(),
            m(s.keep_below),
            if opts.use_srdf { " (applied: --use-srdf)" } else { " (compared, not applied; --use-srdf applies it)" }
        )?;
        for e in close {
            if let SrdfFinding::DisabledButClose { closest, in_contact, samples } = &e.finding {
                writeln!(
                    out,
                    "  [{}, {}] (reason {:?}, line {}): {}",
                    e.link1,
                    e.link2,
                    e.reason,
                    e.line,
                    closeness(*closest, *in_contact, *samples)
                )?;
            }
        }
        if !cmp.dropped_not_in_srdf.is_empty() {
            writeln!(out, "  {} pairs excluded here are not disabled in the SRDF", cmp.dropped_not_in_srdf.len())?;
        }
    }
    if let Some(p) = &o.config_path {
        writeln!(out, "wrote {}", p.display())?;
        writeln!(out, "next: link_distance hull --config {}", p.display())?;
    }
    Ok(())
}
