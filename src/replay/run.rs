//! The replay: every pose message of a bag, in file order, through the node's own [`Monitor`]
//! (same TF buffer, same warm starts), each complete update written to the output bag and added
//! to the summary. Damage in the bag ends reading with a warning; everything computed before it
//! is kept and the output bag is finished properly.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::bag::{cdr, Bag, BagError, McapBagWriter, Progress, RawMessage, TopicFilter};
use crate::msgs::{JointState, MarkerArray, PairDistanceArray, RosMessage, TFMessage};
use crate::pipeline::markers::witness_markers;
use crate::pipeline::{Monitor, MonitorSettings, PoseInput};
use crate::scene::Scene;

use super::summary::{DroppedInputs, ReplaySummary};

/// What to read, what to write.
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    pub bag: PathBuf,
    /// Output bag folder (rosbag2 layout: the folder, an MCAP file and metadata.yaml).
    pub out: Option<PathBuf>,
    pub tf_topic: String,
    pub tf_static_topic: String,
    /// Read poses from this `sensor_msgs/JointState` topic through the URDF's kinematics
    /// instead of `/tf`.
    pub joint_states_topic: Option<String>,
    /// Topic names in the output bag.
    pub distances_topic: String,
    pub markers_topic: Option<String>,
    pub marker_max_distance: f64,
    /// Distance below which time is counted in the summary (metres).
    pub threshold: f64,
    pub settings: MonitorSettings,
}

/// Why a replay could not run at all (damage met while reading is a warning, not this).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error("{bag}: no topic {topic:?} to read poses from; the bag has: {}{hint}", available.join(", "))]
    MissingTopic { bag: String, topic: String, available: Vec<String>, hint: String },
    #[error("{bag}: topic {topic:?} has type {found:?}, expected {expected:?}")]
    WrongType { bag: String, topic: String, found: String, expected: String },
}

/// What the replay did.
#[derive(Clone, Debug)]
pub struct ReplayReport {
    pub summary: ReplaySummary,
    /// Pose messages read (after the topic filter).
    pub messages: u64,
    /// Distance arrays computed (one per complete pose update).
    pub updates: u64,
    pub pair_evaluations: u64,
    /// Time spent in the pipeline (decoding, TF, QLDPA), excluding reading and writing.
    pub compute_time: Duration,
    pub wall_time: Duration,
    /// Everything that went wrong but did not stop the replay, in order.
    pub warnings: Vec<String>,
    /// The output bag's MCAP file, when one was written.
    pub output_file: Option<PathBuf>,
}

/// Told of what the replay does as it goes (progress display, per-update consumers).
pub trait ReplayObserver {
    /// About twice a second: the bag's reading progress and the updates computed so far.
    fn progress(&mut self, _progress: &Progress, _updates: u64) {}
    /// Every computed update, with the bag time of the message that triggered it.
    fn update(&mut self, _snapshot: &crate::pipeline::Snapshot, _log_time_ns: i64) {}
}

/// An observer that ignores everything.
pub struct Quiet;
impl ReplayObserver for Quiet {}

/// At most this many undecodable messages are listed one by one; the rest are counted.
const LISTED_DECODE_ERRORS: usize = 5;

/// Runs the replay of `opts.bag` on `scene`.
pub fn replay(
    scene: Arc<Scene>,
    opts: &ReplayOptions,
    observer: &mut dyn ReplayObserver,
) -> Result<ReplayReport, ReplayError> {
    let started = Instant::now();
    let bag = Bag::open(&opts.bag)?;
    let bag_name = opts.bag.display().to_string();
    let mut warnings = Vec::new();
    if let Some(w) = bag.open_warning() {
        warnings.push(w.to_string());
    }
    let available: Vec<String> = bag.topics().iter().map(|t| format!("{} ({})", t.name, t.type_name)).collect();
    let check = |topic: &str, expected: &str, required: bool, hint: String| -> Result<bool, ReplayError> {
        match bag.topic(topic) {
            Some(t) if t.type_name == expected => Ok(true),
            Some(t) => Err(ReplayError::WrongType {
                bag: bag_name.clone(),
                topic: topic.into(),
                found: t.type_name.clone(),
                expected: expected.into(),
            }),
            None if required => Err(ReplayError::MissingTopic {
                bag: bag_name.clone(),
                topic: topic.into(),
                available: available.clone(),
                hint,
            }),
            None => Ok(false),
        }
    };
    let mut topics = Vec::new();
    let mut settings = opts.settings.clone();
    match &opts.joint_states_topic {
        Some(js) => {
            check(js, JointState::TYPE_NAME, true, String::new())?;
            topics.push(js.clone());
            settings.input = PoseInput::JointStates;
        }
        None => {
            let js_hint = bag
                .topics()
                .iter()
                .find(|t| t.type_name == JointState::TYPE_NAME)
                .map(|t| format!(" (it has joint states on {}: try --joint-states {})", t.name, t.name))
                .unwrap_or_default();
            let remap_hint = bag
                .topics()
                .iter()
                .find(|t| t.type_name == TFMessage::TYPE_NAME && t.name != opts.tf_static_topic)
                .map(|t| format!(" (it has {} on {}: try --tf-topic {})", TFMessage::TYPE_NAME, t.name, t.name))
                .unwrap_or(js_hint);
            check(&opts.tf_topic, TFMessage::TYPE_NAME, true, remap_hint)?;
            topics.push(opts.tf_topic.clone());
        }
    }
    // Static transforms matter with either input (the root link may sit under a fixed frame).
    if check(&opts.tf_static_topic, TFMessage::TYPE_NAME, false, String::new())? {
        topics.push(opts.tf_static_topic.clone());
    } else if opts.joint_states_topic.is_none() {
        warnings.push(format!(
            "{bag_name}: no {} topic: only the transforms on {} are used",
            opts.tf_static_topic, opts.tf_topic
        ));
    }

    let mut writer = match &opts.out {
        Some(out) => {
            let mut w = McapBagWriter::create(out)?;
            w.add_topic(&opts.distances_topic, PairDistanceArray::TYPE_NAME, &PairDistanceArray::definition(), None)?;
            if let Some(m) = &opts.markers_topic {
                w.add_topic(m, MarkerArray::TYPE_NAME, &MarkerArray::definition(), None)?;
            }
            Some(w)
        }
        None => None,
    };

    let mut monitor = Monitor::new(scene.clone(), settings);
    let mut summary = ReplaySummary::new(monitor.pair_names(), opts.threshold);
    let mut report = ReplayReport {
        summary: ReplaySummary::new(&[], opts.threshold),
        messages: 0,
        updates: 0,
        pair_evaluations: 0,
        compute_time: Duration::ZERO,
        wall_time: Duration::ZERO,
        warnings: Vec::new(),
        output_file: writer.as_ref().map(|w| w.file_path().to_path_buf()),
    };
    let mut decode_errors = 0usize;
    let mut rejected = 0u64;
    let mut refused_js = 0u64;
    let mut ignored_names = 0u64;
    let mut without_distance = 0u64;
    let mut last_progress = Instant::now();
    let mut write_failed = false;
    let mut messages = bag.messages(&TopicFilter::topics(topics));
    while let Some(item) = messages.next() {
        let m = match item {
            Ok(m) => m,
            Err(e) => {
                let ends = e.ends_file();
                // Opening may already have seen the same damage (summary-less file): say it once.
                let text = e.to_string();
                warnings.retain(|w| *w != text);
                warnings.push(if ends {
                    format!("{e}; reading stopped there, results up to it are kept")
                } else {
                    e.to_string()
                });
                continue;
            }
        };
        report.messages += 1;
        let t0 = Instant::now();
        // Whether the message calls for a snapshot, by the monitor's rule (the node's too).
        let due = if Some(&m.topic) == opts.joint_states_topic.as_ref() {
            match cdr::decode::<JointState>(&m.data) {
                Ok(js) => match monitor.apply_joint_state(&js) {
                    Ok(ignored) => {
                        if ignored > 0 && ignored_names == 0 {
                            warnings.push(format!(
                                "{bag_name}: pose message #{} (in read order, {} at {} ns) names {ignored} joints that are not independent \
                                 joints of the robot: ignored (all such names are counted in the summary)",
                                m.index + 1, m.topic, m.log_time_ns
                            ));
                        }
                        ignored_names += ignored as u64;
                        true
                    }
                    Err(e) => {
                        refused_js += 1;
                        if refused_js <= LISTED_DECODE_ERRORS as u64 {
                            warnings.push(format!(
                                "{bag_name}: pose message #{} (in read order, {} at {} ns): {e}",
                                m.index + 1,
                                m.topic,
                                m.log_time_ns
                            ));
                        }
                        false
                    }
                },
                Err(e) => {
                    note_undecodable(&mut warnings, &mut decode_errors, &bag_name, &m, &e);
                    false
                }
            }
        } else {
            match cdr::decode::<TFMessage>(&m.data) {
                Ok(tf) => {
                    // The bag's clock is the log time: a transform stamped ahead of it is ordered as
                    // if stamped then, as the node does with its clock.
                    let is_static = m.topic == opts.tf_static_topic;
                    let u = monitor.apply_tf_at(&tf, is_static, m.log_time_ns);
                    for r in &u.rejected {
                        if rejected < LISTED_DECODE_ERRORS as u64 {
                            rejected += 1;
                            warnings.push(format!(
                                "{bag_name}: pose message #{} (in read order) on {} at {} ns: {r}",
                                m.index + 1,
                                m.topic,
                                m.log_time_ns
                            ));
                        }
                    }
                    monitor.update_due(&u, is_static)
                }
                Err(e) => {
                    note_undecodable(&mut warnings, &mut decode_errors, &bag_name, &m, &e);
                    false
                }
            }
        };
        let snap = if due {
            // One evaluation, kept when it has output; one without is counted, and the first named.
            let snap = monitor.evaluate(m.log_time_ns);
            let kept = snap.has_output();
            if !kept {
                without_distance += 1;
                if without_distance == 1 {
                    let why = snap.pairs.iter().find_map(|r| r.outcome.reason()).unwrap_or_default();
                    warnings.push(format!(
                        "{bag_name}: pose message #{} (in read order) on {} at {} ns left no pair with a distance ({why}); \
                         no output for it (all such updates are counted in the summary)",
                        m.index + 1, m.topic, m.log_time_ns
                    ));
                }
            }
            Some(snap).filter(|_| kept)
        } else {
            None
        };
        if let Some(snap) = snap {
            report.compute_time += t0.elapsed();
            report.updates += 1;
            report.pair_evaluations += snap.pairs.len() as u64;
            summary.add(&snap, m.log_time_ns);
            observer.update(&snap, m.log_time_ns);
            if let (Some(w), false) = (writer.as_mut(), write_failed) {
                let mut r = w.write(&opts.distances_topic, m.log_time_ns.max(0), &cdr::encode(&snap.to_msg()));
                if let (Ok(()), Some(mt)) = (&r, &opts.markers_topic) {
                    r = w.write(
                        mt,
                        m.log_time_ns.max(0),
                        &cdr::encode(&witness_markers(&snap, opts.marker_max_distance, 0.005)),
                    );
                }
                if let Err(e) = r {
                    warnings.push(format!("{e}; the output bag stops here, the summary goes on"));
                    write_failed = true;
                }
            }
        } else {
            report.compute_time += t0.elapsed();
        }
        if last_progress.elapsed() >= Duration::from_millis(500) {
            observer.progress(&messages.progress(), report.updates);
            last_progress = Instant::now();
        }
    }
    observer.progress(&messages.progress(), report.updates);
    let order = messages.order().clone();
    if order.out_of_order > 0 {
        let first = order.first.as_ref().map(|f| {
            format!(
                " (first: pose message #{} in read order, on {} at {} ns, after {} ns)",
                f.index + 1,
                f.topic,
                f.log_time_ns,
                f.previous_max_ns
            )
        });
        let dropped = match (&opts.joint_states_topic, monitor.tf_buffer().out_of_order_count()) {
            (None, 0) => {
                ", and the TF buffer took their transforms: stamped at or before the bag's clock (its log time), \
                          they are current, whatever was held from before the clock went back"
                    .to_string()
            }
            (None, n) => format!(", and the TF buffer dropped the transforms older than the ones it held ({n} in all)"),
            (Some(_), _) => String::new(),
        };
        warnings.push(format!(
            "{bag_name}: {} pose messages have log times earlier than a message before them{}; they were replayed in file \
             order, as recorded{dropped}",
            order.out_of_order,
            first.unwrap_or_default(),
        ));
    }
    if decode_errors > LISTED_DECODE_ERRORS {
        warnings
            .push(format!("{bag_name}: {} more undecodable messages not listed", decode_errors - LISTED_DECODE_ERRORS));
    }
    let tf = monitor.tf_buffer();
    let refused_total = tf.refused_total();
    if refused_total > rejected {
        warnings.push(format!("{bag_name}: {} more rejected transforms not listed", refused_total - rejected));
    }
    if refused_js > LISTED_DECODE_ERRORS as u64 {
        warnings.push(format!(
            "{bag_name}: {} more refused joint-state messages not listed",
            refused_js - LISTED_DECODE_ERRORS as u64
        ));
    }
    if tf.evicted_count() > 0 {
        warnings.push(format!(
            "{bag_name}: the TF buffer dropped {} frames the scene does not need to stay within its limits ({} frames held at the end)",
            tf.evicted_count(),
            tf.frame_count()
        ));
    }
    if without_distance > 1 {
        warnings.push(format!("{bag_name}: {without_distance} pose updates in all left no pair with a distance"));
    }
    summary.dropped = DroppedInputs {
        refused_transforms: tf.refused_counts().iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        evicted_frames: tf.evicted_count(),
        refused_joint_states: refused_js,
        ignored_joint_names: ignored_names,
        undecodable_messages: decode_errors as u64,
        updates_without_distance: without_distance,
    };
    // Frames that never appeared: name them once, with the pairs they cost. A pair FAR in every
    // update (beyond its max_distance throughout) is not a problem: not named.
    let always_far =
        |p: &crate::replay::summary::PairSummary| !p.statuses.is_empty() && p.statuses.keys().all(|s| *s == "far");
    let never: Vec<String> = summary
        .pairs
        .iter()
        .filter(|p| p.min.is_none() && !always_far(p))
        .map(|p| format!("{} / {}", p.body_a, p.body_b))
        .collect();
    if !never.is_empty() {
        let frames: Vec<String> = scene
            .links()
            .iter()
            .map(|l| l.name.clone())
            .filter(|n| monitor.tf_buffer().lookup(n).is_err() && opts.joint_states_topic.is_none())
            .collect();
        warnings.push(format!(
            "{bag_name}: {} pairs never had a distance ({}){}",
            never.len(),
            never.join(", "),
            if frames.is_empty() {
                String::new()
            } else {
                format!("; frames never connected to {:?}: {}", monitor.fixed_frame(), frames.join(", "))
            }
        ));
    }
    if let Some(mut w) = writer {
        if let Err(e) = w.finish() {
            warnings.push(format!("finishing the output bag failed: {e}"));
        }
    }
    report.summary = summary;
    report.warnings = warnings;
    report.wall_time = started.elapsed();
    Ok(report)
}

/// Counts a pose message that does not decode, and lists the first [`LISTED_DECODE_ERRORS`] of
/// them by their place in the bag.
fn note_undecodable(
    warnings: &mut Vec<String>,
    count: &mut usize,
    bag_name: &str,
    m: &RawMessage,
    e: &dyn std::fmt::Display,
) {
    *count += 1;
    if *count <= LISTED_DECODE_ERRORS {
        warnings.push(format!(
            "{bag_name}: pose message #{} (in read order) on {} at {} ns is undecodable: {e}; skipped",
            m.index + 1,
            m.topic,
            m.log_time_ns
        ));
    }
}
