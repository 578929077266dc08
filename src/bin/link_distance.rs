//! `link_distance`: command-line front end of link_distance_monitor.

use std::fs::File;
use std::io::{self, BufReader};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use link_distance_monitor::cli::export::ExportFormat;
use link_distance_monitor::cli::hull::{run_hull_command, HullCommandError, HullCommandOptions};
use link_distance_monitor::cli::query::{run_query, QueryOptions};
use link_distance_monitor::geometry::QueryParams;
use link_distance_monitor::input_file::{check_regular, InputFileError, SpecialFile};
use link_distance_monitor::replay::plot::{PlotOptions, PlotScale};
use link_distance_monitor::scene::SceneError;

#[derive(Parser)]
#[command(
    name = "link_distance",
    version,
    about = "Exact distances between robot links and obstacles (QLDPA): the ROS 2 node, its demo, bag replay, hulls and queries"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// One value, parsed once at start-up: the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Run the ROS 2 node (ROS arguments: `link_distance node --ros-args -p config_file:=...`;
    /// `link_distance node --help` lists its parameters).
    Node {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        ros_args: Vec<String>,
    },
    /// The demo: the node on the bundled robot, the bundled pose bag played to it over DDS (in a
    /// private network namespace), a live summary, then the same bag replayed offline and compared.
    Demo {
        /// Pose bag to play (rosbag2: MCAP or sqlite3, folder or file).
        #[arg(long, default_value = "bags/demo_arm.mcap")]
        bag: PathBuf,
        /// URDF; default: the config's `urdf:`.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Pairs config.
        #[arg(long, default_value = "config/demo_pairs.yaml")]
        config: PathBuf,
        /// Playback speed (1 = as recorded).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Do not enter a private network namespace (DDS stays limited to 127.0.0.1).
        #[arg(long)]
        no_isolation: bool,
        /// DDS domain (default 0 in the private namespace, 77 outside it).
        #[arg(long)]
        domain: Option<u16>,
    },
    /// Replay a recorded pose bag through the node's pipeline offline: summary (minimum distance
    /// and signed distance per pair, the deepest overlap, when, time below a threshold,
    /// statuses), optional output bag, CSV, JSON, plot.
    Replay {
        /// Input bag: a rosbag2 folder (metadata.yaml) or an .mcap / .db3 file.
        #[arg(long)]
        bag: PathBuf,
        /// Pairs config (YAML). Without it (and with --urdf): every link with collision geometry,
        /// adjacent pairs skipped, the SRDF next to the URDF (same stem) if there is one.
        #[arg(long)]
        config: Option<PathBuf>,
        /// URDF; default: the config's `urdf:`. Give --urdf, --config or both.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Extra folder to search for package:// URIs; repeatable.
        #[arg(long = "package-path")]
        package_paths: Vec<PathBuf>,
        /// Output bag folder (MCAP, with the distance arrays; never overwritten).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write RViz markers to the output bag.
        #[arg(long)]
        markers: bool,
        /// Every pair at every update as CSV (with signed_distance_m: minus the depth when the
        /// hulls overlap).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// The summary as JSON.
        #[arg(long)]
        summary_json: Option<PathBuf>,
        /// Plot of signed distance over time for the closest pairs (.svg or .png); overlaps
        /// reach below 0.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Pairs in the plot.
        #[arg(long, default_value_t = 6)]
        plot_pairs: usize,
        /// Distance axis of --plot: linear, symlog (linear near 0, logarithmic beyond, both signs:
        /// millimetre near misses and overlaps next to metre-scale motion) or log (values <= 0
        /// drawn at the floor).
        #[arg(long, value_enum, default_value_t = PlotScale::Linear)]
        plot_scale: PlotScale,
        /// Half-width (metres) of symlog's linear band around 0; default a tenth of --threshold
        /// rounded down to a power of ten.
        #[arg(long)]
        plot_linear_within: Option<f64>,
        /// Time below this distance (metres) is reported per pair.
        #[arg(long, default_value_t = 0.01)]
        threshold: f64,
        /// Topic of the dynamic transforms.
        #[arg(long, default_value = "/tf")]
        tf_topic: String,
        /// Topic of the static transforms.
        #[arg(long, default_value = "/tf_static")]
        tf_static_topic: String,
        /// Take poses from this sensor_msgs/JointState topic and the URDF's kinematics instead of /tf.
        #[arg(long)]
        joint_states: Option<String>,
        /// Frame of the results; default: the URDF's root link.
        #[arg(long)]
        fixed_frame: Option<String>,
        /// A pose older than this (seconds, bag time) makes its pairs stale; 0 disables.
        #[arg(long, default_value_t = 0.5)]
        max_pose_age: f64,
        /// A pose stamped more than this (seconds) ahead of its message's bag time makes its
        /// pairs stale (a recorder whose clock disagreed with the publisher's); 0 disables.
        #[arg(long, default_value_t = 2.0)]
        max_future_stamp: f64,
        /// Start every query cold (no warm start from the previous update).
        #[arg(long)]
        no_warm_start: bool,
        /// Compute each pair's gradient row d(signed distance)/dq (CSV columns jacobian_status,
        /// distance_rate_mps and dd_dq_<joint>; row statuses and the largest row norm in the
        /// summary); distance rates need --joint-states-topic (its velocities).
        #[arg(long)]
        jacobians: bool,
        /// No progress lines on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Write a commented pairs config for a robot from its URDF: adjacent pairs skipped, pairs in
    /// contact in every sampled configuration and pairs proven never close excluded, each with
    /// its reason; an SRDF next to the URDF (or --srdf) is compared with the result.
    Init {
        /// The robot's URDF (xacro must be expanded first).
        #[arg(long)]
        urdf: PathBuf,
        /// MoveIt SRDF to compare with; default: the URDF's name with .srdf, if that file exists.
        #[arg(long, conflicts_with = "no_srdf")]
        srdf: Option<PathBuf>,
        /// Do not look for an SRDF next to the URDF.
        #[arg(long)]
        no_srdf: bool,
        /// Also drop the SRDF's disabled pairs (writes `srdf:` into the config).
        #[arg(long)]
        use_srdf: bool,
        /// Output file; default ROBOT_pairs.yaml in the current folder; `-` writes to stdout.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
        /// Joint configurations sampled (uniform within the limits; the first is the default one).
        #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
        samples: u64,
        /// Seed of the sampling (the same seed gives the same config).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Distance (metres) that matters: a pair proven never closer is excluded, a pair never
        /// closer in any sample is marked (and kept unless --drop-far).
        #[arg(long, default_value_t = 0.05)]
        keep_below: f64,
        /// Also exclude pairs never closer than --keep-below in any sample, though not proven.
        #[arg(long)]
        drop_far: bool,
        /// Keep pairs in contact in every sample whose contact is not proven (by default they are
        /// excluded, as MoveIt's Setup Assistant does, at 100 % of the samples).
        #[arg(long)]
        keep_unproven_contact: bool,
        /// Proofs over the joint ranges are tried for pairs moved by at most this many joints.
        #[arg(long, default_value_t = 3)]
        max_proof_joints: usize,
        /// Extra folder to search for package:// URIs; repeatable.
        #[arg(long = "package-path")]
        package_paths: Vec<PathBuf>,
        /// Every pair's figures, proof and the SRDF comparison as JSON.
        #[arg(long)]
        report: Option<PathBuf>,
        /// No progress lines on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Answer distance cases given as JSON Lines (one case a line) from a file or stdin.
    Query {
        /// Input file; `-` or absent reads stdin.
        input: Option<PathBuf>,
        /// Time each case N times (cold queries, no warm start carried over) and report the median.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        repeat: u32,
        /// Convergence threshold EPS of the swap-algorithm steps (absolute length).
        #[arg(long, default_value_t = QueryParams::default().eps)]
        eps: f64,
        /// Relaxation parameter t of the swap step (0 <= t < 1).
        #[arg(long, default_value_t = 0.0)]
        t: f64,
        /// Attach an optimality certificate (`geometry::certify` of the result: the separating-plane
        /// check, and for overlaps what it checks of the depth) to every answer.
        #[arg(long)]
        certify: bool,
        /// Run QLDPA's descent exactly as the paper does: scan all of N(A) and N(B) instead of only
        /// the faces containing the witness points, and skip the local slab proof.
        #[arg(long)]
        paper: bool,
    },
    /// Build the link hulls of a URDF for a pairs config: print each monitored body's hull
    /// (vertices, faces, volume, bounding box, error, source files) and the pairs; optionally
    /// export the hulls.
    Hull {
        /// URDF file (xacro must be expanded first); default: the config's `urdf:`. Give
        /// --urdf, --config or both.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Pairs config (YAML), e.g. config/demo_pairs.yaml. Without it (and with --urdf): every
        /// link with collision geometry, adjacent pairs skipped, the SRDF next to the URDF (same
        /// stem) if there is one.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Extra folder to search for package:// URIs (after the config's package_paths); repeatable.
        #[arg(long = "package-path")]
        package_paths: Vec<PathBuf>,
        /// Write each body's hull into this folder.
        #[arg(long)]
        export_dir: Option<PathBuf>,
        /// Export format: stl (binary) or obj.
        #[arg(long, default_value = "stl")]
        format: ExportFormat,
    },
}

/// Opens the `query` input. A directory is refused by name (reading one fails on every line);
/// FIFOs and devices are accepted, since the command streams (`query <(producer)`), and the
/// line limit bounds what they can make it hold.
fn open_query_input(path: &Path) -> Result<File, InputFileError> {
    if let Err(
        e @ (InputFileError::NotFound { .. } | InputFileError::NotRegular { kind: SpecialFile::Directory, .. }),
    ) = check_regular(path, "query input")
    {
        return Err(e);
    }
    File::open(path).map_err(|source| InputFileError::Io { what: "query input", path: path.to_path_buf(), source })
}

fn main() -> ExitCode {
    // `node` takes the ROS command line as launch_ros builds it, which clap cannot parse.
    let mut raw = std::env::args_os();
    let _program = raw.next();
    let rest: Vec<std::ffi::OsString> = raw.collect();
    if rest.first().is_some_and(|a| a == "node") {
        return link_distance_monitor::ros::launch::node_main(rest[1..].to_vec());
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Node { .. } => unreachable!("`node` is dispatched before clap"),
        Command::Demo { bag, urdf, config, speed, no_isolation, domain } => {
            if !(speed > 0.0 && speed.is_finite()) {
                eprintln!("error: --speed must be a positive number, got {speed}");
                return ExitCode::from(2);
            }
            let opts = link_distance_monitor::cli::demo::DemoOptions { bag, urdf, config, speed, no_isolation, domain };
            match link_distance_monitor::cli::demo::run_demo(&opts) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Command::Replay {
            bag,
            config,
            urdf,
            package_paths,
            out,
            markers,
            csv,
            summary_json,
            plot,
            plot_pairs,
            plot_scale,
            plot_linear_within,
            threshold,
            tf_topic,
            tf_static_topic,
            joint_states,
            fixed_frame,
            max_pose_age,
            max_future_stamp,
            no_warm_start,
            jacobians,
            quiet,
        } => {
            use link_distance_monitor::cli::replay::{run_replay_command, ReplayCommand};
            use link_distance_monitor::pipeline::MonitorSettings;
            use link_distance_monitor::replay::run::ReplayOptions;
            let cmd = ReplayCommand {
                urdf,
                config,
                package_paths,
                replay: ReplayOptions {
                    bag,
                    out,
                    tf_topic,
                    tf_static_topic,
                    joint_states_topic: joint_states,
                    distances_topic: "/link_distance_monitor/distances".into(),
                    markers_topic: markers.then(|| "/link_distance_monitor/markers".to_string()),
                    marker_max_distance: 0.3,
                    threshold,
                    settings: MonitorSettings {
                        fixed_frame,
                        max_pose_age,
                        max_future_stamp,
                        warm_start: !no_warm_start,
                        jacobians,
                        ..Default::default()
                    },
                },
                csv,
                summary_json,
                plot,
                plot_pairs,
                plot_options: PlotOptions { scale: plot_scale, linear_within: plot_linear_within },
                quiet,
            };
            match run_replay_command(&cmd, &mut io::stdout().lock()) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    let unusable =
                        matches!(e, link_distance_monitor::cli::replay::ReplayCommandError::Scene(SceneError::NoRobot));
                    ExitCode::from(if unusable { 2 } else { 1 })
                }
            }
        }
        Command::Hull { urdf, config, package_paths, export_dir, format } => {
            let opts = HullCommandOptions { urdf, config, package_paths, export_dir, format };
            match run_hull_command(&opts, &mut io::stdout().lock()) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    let unusable = matches!(e, HullCommandError::Scene(SceneError::NoRobot));
                    ExitCode::from(if unusable { 2 } else { 1 })
                }
            }
        }
        Command::Init {
            urdf,
            srdf,
            no_srdf,
            use_srdf,
            out,
            force,
            samples,
            seed,
            keep_below,
            drop_far,
            keep_unproven_contact,
            max_proof_joints,
            package_paths,
            report,
            quiet,
        } => {
            use link_distance_monitor::cli::init::{run_init, InitOptions};
            use link_distance_monitor::survey::SurveyOptions;
            if !(keep_below > 0.0 && keep_below.is_finite()) {
                eprintln!("error: --keep-below must be a positive distance in metres, got {keep_below}");
                return ExitCode::from(2);
            }
            // The program as its name (not the path it was run from), the arguments as given.
            let command_line = std::iter::once("link_distance".to_string())
                .chain(std::env::args().skip(1).map(|a| if a.contains(' ') { format!("{a:?}") } else { a }))
                .collect::<Vec<_>>()
                .join(" ");
            let opts = InitOptions {
                urdf,
                srdf,
                no_srdf,
                out,
                force,
                package_paths,
                survey: SurveyOptions {
                    samples: samples as usize,
                    seed,
                    keep_below,
                    max_proof_joints,
                    ..Default::default()
                },
                drop_far,
                keep_unproven_contact,
                use_srdf,
                report,
                quiet,
                command_line,
            };
            match run_init(&opts, &mut io::stdout().lock()) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Command::Query { input, repeat, eps, t, certify, paper } => {
            if !(eps > 0.0 && eps.is_finite()) {
                eprintln!("error: --eps must be a positive number, got {eps}");
                return ExitCode::from(2);
            }
            if !(0.0..1.0).contains(&t) {
                eprintln!("error: --t must be in [0, 1), got {t}");
                return ExitCode::from(2);
            }
            let base = if paper { QueryParams::paper() } else { QueryParams::default() };
            let params = QueryParams { eps, t, ..base };
            let opts = QueryOptions { params, repeat, certify };
            let stdout = io::stdout().lock();
            let result = match input.as_deref() {
                None => run_query(io::stdin().lock(), stdout, &opts),
                Some(p) if p.as_os_str() == "-" => run_query(io::stdin().lock(), stdout, &opts),
                Some(p) => match open_query_input(p) {
                    Ok(f) => run_query(BufReader::new(f), stdout, &opts),
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(2);
                    }
                },
            };
            match result {
                Ok((ok, 0)) => {
                    eprintln!("{ok} cases answered");
                    ExitCode::SUCCESS
                }
                Ok((ok, failed)) => {
                    eprintln!("{ok} cases answered, {failed} failed (see the \"error\" lines)");
                    ExitCode::from(1)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
            }
        }
    }
}
