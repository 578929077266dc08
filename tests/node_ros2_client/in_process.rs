//! The node in this process (`run_node` on a tokio runtime), started beside a peer.

use super::*;

pub(crate) fn in_process_config(
    domain: u16,
    max_pose_age: f64,
    mapping: ServiceMapping,
    diagnostics_rate: f64,
) -> NodeConfig {
    NodeConfig {
        node_name: "link_distance_monitor".into(),
        namespace: "/".into(),
        domain_id: domain,
        discovery: DiscoveryScope::Localhost,
        service_mapping: mapping,
        topics: Topics {
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            joint_states: "/joint_states".into(),
            robot_description: "/robot_description".into(),
            clock: "/clock".into(),
            distances: "/link_distance_monitor/distances".into(),
            markers: "/link_distance_monitor/markers".into(),
            diagnostics: "/diagnostics".into(),
            query_service: "/link_distance_monitor/query_distances".into(),
        },
        urdf_file: Some(repo().join(URDF)),
        config_file: repo().join(CONFIG),
        params: NodeParams {
            fixed_frame: FIXED.into(),
            max_pose_age,
            publish_markers: false,
            diagnostics_rate,
            ..NodeParams::default()
        },
        log_level: LogLevel::Info,
        declared_parameters: vec![("max_pose_age".into(), ParameterValue::Double(max_pose_age))],
        print_status: false,
    }
}

/// `run_node` on its own thread and tokio runtime (as `node_main` runs it), stopped by a
/// oneshot in place of SIGINT.
pub(crate) struct InProcessNode {
    pub(crate) stop: Option<tokio::sync::oneshot::Sender<()>>,
    pub(crate) thread: Option<JoinHandle<Result<NodeSummary, NodeError>>>,
}

impl InProcessNode {
    pub(crate) fn start(cfg: NodeConfig) -> InProcessNode {
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("node runtime");
            rt.block_on(run_node(cfg, async move {
                let _ = rx.await;
            }))
        });
        InProcessNode { stop: Some(tx), thread: Some(thread) }
    }

    /// Panics, with what `run_node` returned, if the node has stopped.
    pub(crate) fn assert_running(&mut self, when: &str) {
        if self.thread.as_ref().is_some_and(|t| t.is_finished()) {
            let outcome = match self.thread.take().unwrap().join() {
                Ok(Ok(s)) => format!("returned Ok({s:?})"),
                Ok(Err(e)) => format!("failed: {e}"),
                Err(_) => "panicked".to_string(),
            };
            panic!("the in-process node stopped {when}: run_node {outcome}");
        }
        assert!(self.thread.is_some(), "the in-process node is gone {when}");
    }

    /// Waits until the peer and the node are matched, failing at once if the node stops.
    pub(crate) fn wait_matched(&mut self, peer: &Peer) {
        let what = "the node's /tf and /tf_static readers and its distances writer to match the peer";
        wait_for(MATCH_TIMEOUT, what, || {
            self.assert_running(&format!("while waiting for {what}"));
            (peer.tf.get_subscription_count(&peer.node) >= 1
                && peer.tf_static.get_subscription_count(&peer.node) >= 1
                && peer.distances.get_publisher_count(&peer.node) >= 1)
                .then_some(())
        });
    }

    /// Stops the node (its shutdown future resolves) and returns its summary.
    pub(crate) fn shutdown(mut self) -> NodeSummary {
        self.assert_running("before shutdown");
        let _ = self.stop.take().unwrap().send(());
        let t = self.thread.take().unwrap();
        wait_for(Duration::from_secs(10), "the in-process node to return after shutdown", || {
            t.is_finished().then_some(())
        });
        match t.join() {
            Ok(Ok(s)) => s,
            Ok(Err(e)) => panic!("run_node returned an error: {e}"),
            Err(_) => panic!("the in-process node panicked"),
        }
    }
}

impl Drop for InProcessNode {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
    }
}

/// The peer up, `/tf_static` latched before the node exists, the node started and matched.
pub(crate) fn start_with_peer(robot: &Robot, cfg: NodeConfig) -> (Peer, InProcessNode) {
    let peer = Peer::new("/tf", "/link_distance_monitor/distances", 100);
    let zero = robot.poses(&vec![0.0; robot.dof()]);
    let st = robot.tf(&zero, 0, true);
    assert!(!st.transforms.is_empty(), "the demo has fixed joints");
    peer.tf_static.publish(st).expect("publish /tf_static");
    let mut node = InProcessNode::start(cfg);
    node.wait_matched(&peer);
    (peer, node)
}

pub(crate) fn all_pairs(robot: &Robot) -> Vec<usize> {
    (0..robot.scene.pairs().len()).collect()
}

/// A smooth walk, a big jump, and more: (label, q).
pub(crate) fn configurations(robot: &Robot) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    let base = [0.3, 0.5, 0.7, 0.2, 0.01];
    for k in 0..4 {
        let q: Vec<f64> = base.iter().map(|v| v + 0.03 * k as f64).collect();
        out.push((format!("walk_{k}"), q));
    }
    out.push(("jump_folded".into(), vec![2.8, -1.9, 2.5, 5.0, 0.025]));
    out.push(("reach_ball".into(), vec![0.6, 1.1, 0.9, 0.3, 0.02]));
    out.push(("into_table".into(), vec![0.2, 1.7, 1.6, -1.0, 0.0]));
    out.push(("toward_post".into(), vec![-2.3, -0.7, -1.2, 2.0, 0.03]));
    let mut statuses = BTreeSet::new();
    for (l, q) in &out {
        assert_eq!(q.len(), robot.dof(), "configuration {l}");
        statuses.extend(robot.assert_clear_of_contact(q, l));
    }
    assert!(
        statuses.contains(&PairDistance::STATUS_SEPARATED) && statuses.len() >= 2,
        "statuses of the configurations: {statuses:?}"
    );
    out
}

/// 1 if the first configuration's array came twice: the latched `/tf_static` reached the node
/// after the first `/tf` message (the writer delivers historical samples after the match, so it
/// can), completing the poses again (the node then publishes, stamped as that first `/tf`);
/// else 0. Any other repeated stamp fails.
pub(crate) fn extra_static_array(received: &[PairDistanceArray], first_stamp: i64) -> u64 {
    let n_first = received.iter().filter(|m| stamp_ns(&m.header) == first_stamp).count() as u64;
    assert!((1..=2).contains(&n_first), "{n_first} arrays stamped as the first /tf message");
    if n_first == 2 {
        let k = received.iter().rposition(|m| stamp_ns(&m.header) == first_stamp).unwrap();
        assert!(k == 1, "the repeated array of the first /tf message comes right after it, not at index {k}");
    }
    n_first - 1
}

pub(crate) fn pose_msg(iso: &Isometry3<f64>) -> Pose {
    let t = transform("x", "y", iso, 0).transform;
    Pose { position: Point { x: t.translation.x, y: t.translation.y, z: t.translation.z }, orientation: t.rotation }
}
