//! Item 3: two processes (`link_distance node`): remapped names, a params file, parameter
//! services and SIGINT.

use super::*;

#[test]
fn two_process_remapped_params_file_parameter_services_sigint() {
    let Some(_iso) = isolated("two_process::two_process_remapped_params_file_parameter_services_sigint") else {
        return;
    };
    let robot = Robot::load();
    let pairs = all_pairs(&robot);
    // launch_ros' format: `/**` (what it writes for a dict) and an entry for this node's FQN;
    // an entry for another node must not apply.
    let params_file = std::env::temp_dir().join(format!("ldm_node_ros2_client_{}.yaml", std::process::id()));
    std::fs::write(
        &params_file,
        format!(
            "/**:\n  ros__parameters:\n    urdf_file: {URDF}\n    config_file: {CONFIG}\n    fixed_frame: {FIXED}\n    warn_distance: 0.05\n    publish_markers: false\n\
             /robot1/mon:\n  ros__parameters:\n    diagnostics_rate: 4.0\n    max_swap_iterations: 20000\n\
             /robot2/mon:\n  ros__parameters:\n    warn_distance: 9.0\n"
        ),
    )
    .expect("write the params file");
    let mut node = NodeProcess::spawn(&[
        "node",
        "--ros-args",
        "-r",
        "__node:=mon",
        "-r",
        "__ns:=/robot1",
        "-r",
        "/tf:=/robot1/tf",
        "--params-file",
        params_file.to_str().unwrap(),
        "-p",
        &format!("max_pose_age:={MAX_POSE_AGE}"),
        "-p",
        "max_descent_steps:=200000",
    ]);
    let ready = node.wait_ready(Duration::from_secs(120));
    assert!(
        ready.contains("node /robot1/mon") && ready.contains("publishing /robot1/mon/distances"),
        "ready line: {ready}"
    );

    let mut peer = Peer::new("/robot1/tf", "/robot1/mon/distances", 100);
    let plain_tf_t = peer
        .node
        .create_topic(&topic_name("/tf"), message_type("tf2_msgs/msg/TFMessage"), &tf_qos(100))
        .expect("/tf topic");
    let plain_tf: Publisher<TFMessage> = peer.node.create_publisher(&plain_tf_t, None).expect("/tf publisher");
    peer.tf_static.publish(robot.tf(&robot.poses(&vec![0.0; robot.dof()]), 0, true)).expect("publish /tf_static");
    peer.wait_node_matched();
    // Discovery of the node's readers is done (its /robot1/tf and /tf_static readers matched):
    // it has none on /tf.
    assert_eq!(
        plain_tf.get_subscription_count(&peer.node),
        0,
        "the node reads /tf although /tf is remapped to /robot1/tf"
    );

    // Poses on /tf (ignored) and on /robot1/tf (used), interleaved.
    let configs = configurations(&robot);
    let mut ignored_stamps = Vec::new();
    let mut used = Vec::new();
    for (k, (label, q)) in configs.iter().take(4).enumerate() {
        let poses = robot.poses(q);
        let decoy = robot.poses(&configs[7 - k].1);
        let s_decoy = wall_ns();
        plain_tf.publish(robot.tf(&decoy, s_decoy, false)).expect("publish /tf");
        ignored_stamps.push(s_decoy);
        let from = peer.received.len();
        let mut s = wall_ns();
        // Fresh poses until answered (max_pose_age 0.3 s; retry rather than depend on speed).
        let at = loop {
            peer.publish(robot.tf(&poses, s, false));
            let deadline = Instant::now() + Duration::from_millis(500);
            let mut found = None;
            while found.is_none() && Instant::now() < deadline {
                peer.pump();
                found = (from..peer.received.len()).find(|&i| {
                    stamp_ns(&peer.received[i].header) == s && peer.received[i].pairs.iter().all(|p| p.has_distance())
                });
                std::thread::sleep(Duration::from_millis(5));
            }
            if let Some(i) = found {
                break i;
            }
            assert!(used.len() < 100, "no fully computed array on /robot1/mon/distances for configuration {label}");
            used.push((s, poses.clone()));
            s = wall_ns();
        };
        used.push((s, poses.clone()));
        check_array(
            &robot,
            &peer.received[at].clone(),
            &pairs,
            &poses,
            Expect::Computed,
            None,
            &format!("{label} via /robot1/tf"),
        );
    }
    // Every array: before the first /robot1/tf message, only /tf_static is known and the node
    // says so on its timer (pose missing); after it, the poses of one message sent on /robot1/tf.
    peer.pump();
    let mut seen_poses = false;
    let zero = robot.poses(&vec![0.0; robot.dof()]);
    for (i, m) in peer.received.iter().enumerate() {
        let st = stamp_ns(&m.header);
        assert!(
            !ignored_stamps.contains(&st),
            "array {i} is stamped as a message sent on /tf: the node read the unremapped topic"
        );
        if m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_MISSING) {
            assert!(!seen_poses, "array {i}: pose missing after poses were received\n{m:?}");
            check_array(&robot, m, &pairs, &zero, Expect::Missing, None, &format!("array {i} (before any /robot1/tf)"));
            continue;
        }
        seen_poses = true;
        let (_, poses) = used
            .iter()
            .find(|(s, _)| *s == st)
            .unwrap_or_else(|| panic!("array {i} stamped {st}: nothing sent with that stamp"));
        let expect = if m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE) {
            Expect::Stale
        } else {
            Expect::Computed
        };
        check_array(&robot, m, &pairs, poses, expect, None, &format!("array {i}"));
    }

    // ---- parameters, as `ros2 param list` / `ros2 param get` see them
    let list: Client<ListParametersRequest, ListParametersResponse> =
        peer.client(ServiceMapping::Enhanced, "/robot1/mon/list_parameters", ("rcl_interfaces", "ListParameters"));
    let names = peer.call(&list, ListParametersRequest { prefixes: vec![], depth: 0 }, "list_parameters").result.names;
    let names: BTreeSet<String> = names.into_iter().collect();
    for n in link_distance_monitor::ros::params::NodeParams::list() {
        assert!(names.contains(n), "ros2 param list: {n:?} missing from {names:?}");
    }
    let get: Client<GetParametersRequest, GetParametersResponse> =
        peer.client(ServiceMapping::Enhanced, "/robot1/mon/get_parameters", ("rcl_interfaces", "GetParameters"));
    let want: Vec<(&str, ParameterValue)> = vec![
        ("urdf_file", ParameterValue::String(URDF.into())),
        ("config_file", ParameterValue::String(CONFIG.into())),
        ("fixed_frame", ParameterValue::String(FIXED.into())),
        ("warn_distance", ParameterValue::Double(0.05)),
        ("publish_markers", ParameterValue::Boolean(false)),
        ("diagnostics_rate", ParameterValue::Double(4.0)),
        ("max_swap_iterations", ParameterValue::Integer(20000)),
        ("max_pose_age", ParameterValue::Double(MAX_POSE_AGE)),
        ("max_descent_steps", ParameterValue::Integer(200000)),
        ("tf_topic", ParameterValue::String("/tf".into())),
        ("publish_rate", ParameterValue::Double(0.0)),
    ];
    let r = peer.call(
        &get,
        GetParametersRequest { names: want.iter().map(|w| w.0.to_string()).collect() },
        "get_parameters",
    );
    assert_eq!(r.values.len(), want.len(), "get_parameters: one value per name");
    for ((n, w), v) in want.iter().zip(r.values) {
        let got = ParameterValue::from(v);
        assert_eq!(&got, w, "ros2 param get /robot1/mon {n}");
    }
    // `ros2 param set`: whatever the node decides, what it reports is what `get` then shows.
    let set: Client<SetParametersRequest, SetParametersResponse> =
        peer.client(ServiceMapping::Enhanced, "/robot1/mon/set_parameters", ("rcl_interfaces", "SetParameters"));
    let r = peer.call(
        &set,
        SetParametersRequest {
            parameter: vec![raw::Parameter { name: "max_pose_age".into(), value: ParameterValue::Double(0.7).into() }],
        },
        "set_parameters",
    );
    assert_eq!(r.results.len(), 1, "set_parameters: one result per parameter");
    println!(
        "ros2 param set /robot1/mon max_pose_age 0.7: successful {}, reason {:?}",
        r.results[0].successful, r.results[0].reason
    );
    assert!(r.results[0].successful || !r.results[0].reason.is_empty(), "a refused set says why");
    let now = peer.call(&get, GetParametersRequest { names: vec!["max_pose_age".into()] }, "get_parameters after set");
    let want_now = if r.results[0].successful { 0.7 } else { MAX_POSE_AGE };
    assert_eq!(
        now.values.into_iter().map(ParameterValue::from).collect::<Vec<_>>(),
        vec![ParameterValue::Double(want_now)],
        "max_pose_age after the set"
    );

    // ---- SIGINT: exit 0, the stopped line, with only the /robot1/tf messages counted.
    node.interrupt_and_check_exit(Duration::from_secs(10));
    let out = node.stdout();
    let stopped = out.lines().find(|l| l.starts_with(STOPPED_PREFIX)).expect("stopped line").to_string();
    let tf_count: u64 = stopped
        .trim_start_matches(STOPPED_PREFIX)
        .split_whitespace()
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no tf message count in {stopped:?}"));
    assert_eq!(
        tf_count,
        used.len() as u64,
        "the node counted {tf_count} tf messages; {} were sent on /robot1/tf and {} on /tf: {stopped}",
        used.len(),
        ignored_stamps.len()
    );
    let _ = std::fs::remove_file(&params_file);
}
