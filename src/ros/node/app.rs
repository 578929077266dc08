//! The running node's state between events, and what it does on each: poses in, evaluation,
//! publishing, the watchdog, diagnostics, the query service, the status line.
//! [`super::run_node`] owns the event loop and hands every event to a [`NodeApp`].

use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::log::LogLevel;
use ros2_client::{MessageInfo, Node, ParameterValue, ReadResult, RmwRequestId};

use super::endpoints::Endpoints;
use super::live::{Live, Retime};
use super::{NodeConfig, NodeSummary};
use crate::msgs::{Clock, JointState, QueryDistancesRequest, TFMessage};
use crate::pipeline::diagnostics::{diagnostics_with_limits, pair_limits, NodeFigures};
use crate::pipeline::markers::{hull_markers, witness_markers};
use crate::pipeline::output::publish_threshold_caveat;
use crate::pipeline::{query, EvalTime, Monitor, MonitorSettings, PairOutcome, PoseInput, Snapshot, TfUpdate};
use crate::ros::log::Logger;
use crate::ros::params::ParamValue;
use crate::ros::rate::RateMeter;
use crate::scene::Scene;

/// The node once its robot is loaded.
pub(super) struct NodeApp<'a> {
    cfg: &'a NodeConfig,
    node: &'a Node,
    ep: &'a Endpoints,
    log: Logger,
    scene: Arc<Scene>,
    monitor: Monitor,
    live: Live,
    summary: NodeSummary,
    /// Distance arrays published per second (`/diagnostics`).
    rate: RateMeter,
    /// The last `/clock` (with `use_sim_time`).
    sim_now: Option<i64>,
    last_snapshot: Option<Snapshot>,
    last_publish: Instant,
    /// With a fixed `publish_rate`: when the oldest pose update not yet published arrived.
    pending_since: Option<Instant>,
    published_at_last_status: u64,
    last_status: Instant,
    hulls_sent: bool,
    /// Largest query reply (bytes): RustDDS 0.15 never delivers a fragmented service reply.
    reply_limit: usize,
}

fn wall_now_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0)
}

impl<'a> NodeApp<'a> {
    /// The node serving `scene`, whose URDF came from `urdf_source` (`UrdfSource::short`); says
    /// it is ready (stdout and log).
    pub fn new(
        cfg: &'a NodeConfig,
        node: &'a Node,
        ep: &'a Endpoints,
        log: Logger,
        scene: Arc<Scene>,
        urdf_source: &str,
    ) -> Self {
        let p = &cfg.params;
        let settings = MonitorSettings {
            fixed_frame: (!p.fixed_frame.is_empty()).then(|| p.fixed_frame.clone()),
            max_pose_age: p.max_pose_age,
            max_future_stamp: p.max_future_stamp,
            params: p.query_params(),
            warm_start: p.warm_start,
            input: if p.use_joint_states { PoseInput::JointStates } else { PoseInput::Tf },
            jacobians: p.publish_jacobians,
        };
        let monitor = Monitor::new(scene.clone(), settings);
        let pairs = scene.pairs().len();
        let node_fqn = if cfg.namespace == "/" {
            format!("/{}", cfg.node_name)
        } else {
            format!("{}/{}", cfg.namespace, cfg.node_name)
        };
        println!(
            "link_distance_monitor ready: node {node_fqn}, robot {:?}, {pairs} pairs, fixed frame {:?}, domain {}, discovery {:?}, publishing {}, URDF from {urdf_source}",
            scene.robot_name(),
            monitor.fixed_frame(),
            cfg.domain_id,
            cfg.discovery,
            cfg.topics.distances
        );
        log.log(
            Some(node),
            LogLevel::Info,
            &format!("monitoring {pairs} pairs of robot {:?} in frame {:?}", scene.robot_name(), monitor.fixed_frame()),
        );
        if let Some(caveat) = publish_threshold_caveat(&scene, p.publish_threshold) {
            log.log(Some(node), LogLevel::Warn, &caveat);
        }
        let path_mtu = crate::ros::dds::smallest_path_mtu(cfg.discovery);
        let reply_limit = query::reply_limit_for_mtu(path_mtu);
        log.log(
            Some(node),
            LogLevel::Info,
            &format!("{}: replies of at most {reply_limit} bytes (path MTU {path_mtu})", cfg.topics.query_service),
        );
        NodeApp {
            cfg,
            node,
            ep,
            log,
            scene,
            monitor,
            live: Live::new(cfg),
            summary: NodeSummary::default(),
            rate: RateMeter::new(),
            sim_now: None,
            last_snapshot: None,
            last_publish: Instant::now(),
            pending_since: None,
            published_at_last_status: 0,
            last_status: Instant::now(),
            hulls_sent: false,
            reply_limit,
        }
    }

    pub fn live(&self) -> &Live {
        &self.live
    }

    /// ROS time: wall time, or with `use_sim_time` the last `/clock` (not started before the
    /// first).
    fn now(&self) -> EvalTime {
        match (self.cfg.params.use_sim_time, self.sim_now) {
            (false, _) => EvalTime::At(wall_now_ns()),
            (true, Some(ns)) => EvalTime::At(ns),
            (true, None) => EvalTime::ClockNotStarted,
        }
    }

    fn warn_throttled(&mut self, key: &str, msg: &str) {
        self.log.log_throttled(Some(self.node), LogLevel::Warn, key, msg);
    }

    /// Applies a parameter change the validator accepted; the timer it needs restarted, if any.
    pub fn apply_parameter(&mut self, name: &str, value: &ParameterValue) -> Option<Retime> {
        let v = ParamValue::try_from(value).ok()?;
        let retime = self.live.apply(name, &v, &mut self.monitor);
        if let Some(Retime::Hulls) = retime {
            self.hulls_sent = false;
        }
        self.log.log(Some(self.node), LogLevel::Info, &format!("parameter {name} set to {v:?}"));
        if name == "publish_threshold" {
            if let Some(caveat) = publish_threshold_caveat(&self.scene, self.live.params.publish_threshold) {
                self.log.log(Some(self.node), LogLevel::Warn, &caveat);
            }
        }
        retime
    }

    /// Takes one `/tf` sample into the monitor, logging what was refused; whether it calls for a
    /// snapshot. `first_received` is moved back to when the sample reached the reader queue.
    pub fn take_tf(&mut self, m: ReadResult<(TFMessage, MessageInfo)>, first_received: &mut Option<Instant>) -> bool {
        let cfg = self.cfg;
        let topic = &cfg.topics.tf;
        self.summary.tf_messages += 1;
        match m {
            Ok((msg, info)) => {
                // Count the time the sample waited in the reader queue: from DDS reception, when
                // the middleware stamped it.
                if let Some(r) = info.received_timestamp() {
                    let waited = wall_now_ns() - r.to_nanos();
                    if waited > 0 {
                        let since = Instant::now().checked_sub(Duration::from_nanos(waited as u64));
                        if let (Some(since), Some(first)) = (since, first_received.as_mut()) {
                            *first = (*first).min(since);
                        }
                    }
                }
                let u = self.monitor.apply_tf_at(&msg, false, self.now());
                self.log_tf_update(&u, topic);
                self.monitor.update_due(&u, false)
            }
            Err(e) => {
                self.summary.undecodable_messages += 1;
                self.warn_throttled("tf-decode", &format!("undecodable message on {topic}: {e}"));
                false
            }
        }
    }

    /// Takes one `/tf_static` sample; when it arrived if it calls for a snapshot.
    pub fn take_tf_static(&mut self, m: ReadResult<(TFMessage, MessageInfo)>) -> Option<Instant> {
        let received = Instant::now();
        let cfg = self.cfg;
        let topic = &cfg.topics.tf_static;
        match m {
            Ok((msg, _)) => {
                let u = self.monitor.apply_tf_at(&msg, true, self.now());
                self.log_tf_update(&u, topic);
                self.monitor.update_due(&u, true).then_some(received)
            }
            Err(e) => {
                self.summary.undecodable_messages += 1;
                self.warn_throttled("tf-static-decode", &format!("undecodable message on {topic}: {e}"));
                None
            }
        }
    }

    /// Counts and logs (throttled, one key per kind: never one per frame name, which a peer
    /// chooses) what a TF message's update refused or dropped.
    fn log_tf_update(&mut self, u: &TfUpdate, topic: &str) {
        self.summary.rejected_transforms += u.rejected_count as u64;
        for r in &u.rejected {
            let total = self.monitor.tf_buffer().refused_counts().get(r.kind()).copied().unwrap_or(0);
            self.warn_throttled(
                &format!("tf-reject-{}", r.kind()),
                &format!("{topic}: {r} ({total} {} so far)", r.kind()),
            );
        }
        if let Some(f) = u.time_jumps.first() {
            self.warn_throttled(
                "tf-jump",
                &format!("{topic}: the clock of frame {f:?} jumped back by more than 1 s; taking the new transforms"),
            );
        }
        if u.evicted > 0 {
            let b = self.monitor.tf_buffer();
            let msg = format!(
                "{topic}: {} frames the scene does not need were dropped to make room ({} dropped so far; {} frames held, {} of them not needed)",
                u.evicted,
                b.evicted_count(),
                b.frame_count(),
                b.spare_frame_count()
            );
            self.warn_throttled("tf-evicted", &msg);
        }
    }

    /// Takes one `/joint_states` sample; when it arrived if the monitor took it and the poses
    /// come from it (under /tf input it is read for the joint velocities only: no update).
    pub fn take_joint_state(&mut self, m: ReadResult<(JointState, MessageInfo)>) -> Option<Instant> {
        let received = Instant::now();
        let cfg = self.cfg;
        let topic = &cfg.topics.joint_states;
        match m {
            Ok((msg, _)) => match self.monitor.apply_joint_state(&msg) {
                Ok(ignored) => {
                    if ignored > 0 {
                        self.summary.ignored_joint_names += ignored as u64;
                        let msg = format!(
                            "{topic}: {ignored} joint names of a message are not independent joints of the robot (mimic joints, other robots): ignored ({} so far)",
                            self.summary.ignored_joint_names
                        );
                        self.warn_throttled("js-ignored", &msg);
                    }
                    (self.monitor.settings().input == PoseInput::JointStates).then_some(received)
                }
                Err(e) => {
                    self.summary.rejected_joint_states += 1;
                    let msg = format!(
                        "{topic}: {e}; the last good positions stay ({} messages refused so far)",
                        self.summary.rejected_joint_states
                    );
                    self.warn_throttled("js-reject", &msg);
                    None
                }
            },
            Err(e) => {
                self.summary.undecodable_messages += 1;
                self.warn_throttled("js-decode", &format!("undecodable message on {topic}: {e}"));
                None
            }
        }
    }

    pub fn take_clock(&mut self, m: ReadResult<(Clock, MessageInfo)>) {
        if let Ok((c, _)) = m {
            self.sim_now = Some(c.clock.as_nanos());
        }
    }

    /// Answers one query request at the current poses.
    pub fn answer(&mut self, r: ReadResult<(RmwRequestId, QueryDistancesRequest)>) {
        let cfg = self.cfg;
        let service = &cfg.topics.query_service;
        match r {
            Ok((id, req)) => {
                self.summary.requests += 1;
                let resp = query::answer_within(&self.monitor, &req, self.now(), self.reply_limit);
                if !resp.success {
                    self.log.log(
                        Some(self.node),
                        LogLevel::Warn,
                        &format!("{service}: request refused: {}", resp.message),
                    );
                }
                if let Err(e) = self.ep.query.send_response(id, resp) {
                    self.log.log(
                        Some(self.node),
                        LogLevel::Error,
                        &format!("{service}: cannot send the response: {e:?}"),
                    );
                }
            }
            Err(e) => {
                self.summary.undecodable_messages += 1;
                self.warn_throttled("req-decode", &format!("undecodable request on {service}: {e}"));
            }
        }
    }

    /// The poses changed (an input that arrived at `received` calls for a snapshot): evaluate
    /// and publish now, or, with a fixed `publish_rate`, at the next tick.
    pub fn poses_updated(&mut self, received: Instant) {
        if self.live.params.publish_rate > 0.0 {
            self.pending_since.get_or_insert(received);
        } else {
            let snap = self.evaluate();
            if snap.has_output() {
                self.publish(snap, Some(received));
            }
        }
    }

    /// The `publish_rate` tick: publishes a snapshot if the poses changed since the last.
    pub fn on_publish_timer(&mut self) {
        if self.live.params.publish_rate > 0.0 {
            if let Some(since) = self.pending_since.take() {
                let snap = self.evaluate();
                self.publish(snap, Some(since));
            }
        }
    }

    /// No fresh poses for `max_pose_age`: publishes anyway (the pairs say stale) and says so,
    /// rather than stay silent.
    pub fn on_watchdog(&mut self) {
        let max_age = self.live.params.max_pose_age;
        if max_age > 0.0
            && self.last_publish.elapsed().as_secs_f64() > max_age
            && self.monitor.tf_buffer().frames().next().is_some()
        {
            let snap = self.evaluate();
            let stale: Vec<String> = snap.pairs.iter().filter_map(|r| r.outcome.reason()).take(3).collect();
            self.publish(snap, None);
            if !stale.is_empty() {
                self.warn_throttled("stale", &format!("no fresh poses: {}", stale.join("; ")));
            }
        }
    }

    /// The `/diagnostics` tick: the last snapshot's statuses with the node's figures, and the
    /// hull markers once.
    pub fn on_diagnostics_timer(&mut self) {
        if self.live.params.diagnostics_rate <= 0.0 {
            return;
        }
        if let Some(snap) = &self.last_snapshot {
            let tf = self.monitor.tf_buffer();
            let figures = NodeFigures {
                updates: self.summary.published,
                publish_rate_hz: self.rate.rate_hz(Instant::now()),
                latency_p50_s: self.summary.latency.quantile(0.5).as_secs_f64(),
                latency_p99_s: self.summary.latency.quantile(0.99).as_secs_f64(),
                rejected_transforms: self.summary.rejected_transforms,
                out_of_order_transforms: tf.out_of_order_count(),
                refused_transforms_by_kind: tf.refused_counts().iter().map(|(k, v)| (k.to_string(), *v)).collect(),
                tf_frames_held: tf.frame_count() as u64,
                tf_frames_evicted: tf.evicted_count(),
                rejected_joint_states: self.summary.rejected_joint_states,
                ignored_joint_names: self.summary.ignored_joint_names,
                undecodable_messages: self.summary.undecodable_messages,
            };
            let limits = pair_limits(&self.scene, self.live.params.warn_distance);
            let limit = |i: usize| limits.get(i).copied().unwrap_or_default();
            let msg = diagnostics_with_limits(snap, &self.cfg.node_name, &limit, &figures, self.now().stamp_ns());
            let _ = self.ep.diagnostics.publish(msg);
        }
        if self.live.params.publish_markers && self.live.params.marker_hulls && !self.hulls_sent {
            self.hulls_sent = self.ep.markers.publish(hull_markers(&self.scene, self.now().stamp_ns())).is_ok();
        }
    }

    /// The one-second tick: with `print_status`, the rate and the closest pair on stdout.
    pub fn on_status_timer(&mut self) {
        if !self.cfg.print_status {
            return;
        }
        let rate =
            (self.summary.published - self.published_at_last_status) as f64 / self.last_status.elapsed().as_secs_f64();
        self.published_at_last_status = self.summary.published;
        self.last_status = Instant::now();
        if let Some(snap) = &self.last_snapshot {
            if let Some(i) = snap.closest {
                let r = &snap.pairs[i];
                // The signed distance: negative (minus the depth) when the hulls overlap.
                let (d, what) = match r.result() {
                    Some(x) if x.status.penetrates() => (x.signed_distance, " (overlap)"),
                    x => (x.map_or(f64::NAN, |x| x.signed_distance), ""),
                };
                println!("{rate:.1} Hz, closest {} / {}: {d:.4} m{what}", r.body_a.plain(), r.body_b.plain());
            }
        }
    }

    /// A snapshot at the current poses (warm starts updated), warning when a pose is stamped
    /// too far ahead of the node's clock.
    fn evaluate(&mut self) -> Snapshot {
        let snap = self.monitor.evaluate(self.now());
        self.warn_future_stamps(&snap);
        snap
    }

    /// Warns (throttled) when `snap` has a pose stamped more than max_future_stamp ahead of the
    /// node's clock. Its pairs say stale, but the cause is outside them: the clocks of this
    /// machine and the pose publisher disagree, `use_sim_time` differs between the two, or a
    /// transform is post-dated by more than max_future_stamp.
    fn warn_future_stamps(&mut self, snap: &Snapshot) {
        let future = snap.pairs.iter().find(|r| matches!(r.outcome, PairOutcome::PoseStale { age, .. } if age < 0.0));
        if let Some(reason) = future.and_then(|r| r.outcome.reason()) {
            let msg = format!(
                "{reason}; check that this machine and the pose publisher agree on the time (clock sync, use_sim_time), \
                 or raise max_future_stamp if the transform is post-dated on purpose"
            );
            self.warn_throttled("future-stamp", &msg);
        }
    }

    /// Publishes `snap` (distances, then the witness markers when enabled) and keeps it for
    /// diagnostics and the status line. `received`: when the oldest input it answers arrived,
    /// for the latency figures (`None` for the watchdog's, which answers none).
    fn publish(&mut self, snap: Snapshot, received: Option<Instant>) {
        if let Err(e) = self.send(&snap, received) {
            self.log.log_throttled(Some(self.node), LogLevel::Error, "publish", &format!("cannot publish: {e}"));
        }
        self.last_publish = Instant::now();
        self.last_snapshot = Some(snap);
    }

    fn send(&mut self, snap: &Snapshot, received: Option<Instant>) -> Result<(), String> {
        self.ep
            .distances
            .publish(snap.to_msg_below(self.live.params.publish_threshold))
            .map_err(|e| format!("{e:?}"))?;
        if let Some(r) = received {
            self.summary.latency.record(r.elapsed());
        }
        self.summary.published += 1;
        self.rate.record(Instant::now());
        if let Some(max_distance) = self.live.markers() {
            self.ep.markers.publish(witness_markers(snap, max_distance, 0.005)).map_err(|e| format!("{e:?}"))?;
        }
        Ok(())
    }

    /// What the node did, and the line it prints when it stops.
    pub fn finish(self) -> (NodeSummary, String) {
        let s = &self.summary;
        let kinds: Vec<String> =
            self.monitor.tf_buffer().refused_counts().iter().map(|(k, v)| format!("{k} {v}")).collect();
        let by_kind = if kinds.is_empty() { String::new() } else { format!(" ({})", kinds.join(", ")) };
        let line = format!(
            "link_distance_monitor stopped: {} tf messages, {} distance arrays published, {} requests, {} rejected transforms{}, {} refused joint-state messages, {} ignored joint names, {} undecodable messages, latency p50 {:.1} us p99 {:.1} us",
            s.tf_messages,
            s.published,
            s.requests,
            s.rejected_transforms,
            by_kind,
            s.rejected_joint_states,
            s.ignored_joint_names,
            s.undecodable_messages,
            s.latency.quantile(0.5).as_secs_f64() * 1e6,
            s.latency.quantile(0.99).as_secs_f64() * 1e6
        );
        (self.summary, line)
    }
}
