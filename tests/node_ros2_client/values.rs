//! Items 1 and 2: published values and the query service, against the oracle.

use super::*;

#[test]
fn in_process_node_distances_and_query_service_match_oracle() {
    let Some(iso) = isolated("values::in_process_node_distances_and_query_service_match_oracle") else { return };
    let robot = Robot::load();
    let configs = configurations(&robot);
    // max_pose_age 0: nothing goes stale, so the query of the current poses below does not
    // depend on how long discovery of the service takes (staleness has its own test).
    let (mut peer, mut node) =
        start_with_peer(&robot, in_process_config(iso.domain, 0.0, ServiceMapping::Enhanced, 1.0));
    let pairs = all_pairs(&robot);

    // ---- /tf configurations, one message each; every array checked against the oracle.
    let mut sent: Vec<(i64, LinkPoses)> = Vec::new();
    let mut checked = 0;
    for (k, (label, q)) in configs.iter().enumerate() {
        let poses = robot.poses(q);
        let stamp = wall_ns();
        let from = peer.received.len();
        peer.publish(robot.tf(&poses, stamp, false));
        let at = peer.wait_computed(from, stamp, label);
        let m = peer.received[at].clone();
        // Stamp = the tf stamp; warm starts from the second update on (the jump included: the
        // warm start is only a hint, the values must still be the oracle's).
        checked +=
            check_array(&robot, &m, &pairs, &poses, Expect::Computed, Some(k > 0), &format!("configuration {label}"));
        sent.push((stamp, poses));
    }
    // Every array the node published carries the poses of one configuration sent.
    peer.pump();
    for (i, m) in peer.received.iter().enumerate() {
        let s = stamp_ns(&m.header);
        let (_, poses) = sent
            .iter()
            .find(|(st, _)| *st == s)
            .unwrap_or_else(|| panic!("array {i} stamped {s}: no configuration had that stamp"));
        check_array(&robot, m, &pairs, poses, Expect::Computed, None, &format!("array {i}"));
    }
    for (s, _) in &sent[1..] {
        assert_eq!(peer.received.iter().filter(|m| stamp_ns(&m.header) == *s).count(), 1, "arrays stamped {s}");
    }
    let arrays = peer.received.len();
    node.assert_running("after the configurations");

    // ---- the query service (Enhanced mapping, as rmw_fastrtps)
    let client: Client<Req, Resp> = peer.client(
        ServiceMapping::Enhanced,
        "/link_distance_monitor/query_distances",
        ("link_distance_monitor", "QueryDistances"),
    );
    let (last_stamp, last_poses) = sent.last().unwrap();
    let mut requests = 0;
    let mut ask = |peer: &Peer, req: Req, what: &str| {
        requests += 1;
        peer.call(&client, req, what)
    };

    // SOURCE_CURRENT: the last configuration, stamped with its poses.
    let r = ask(&peer, Req { source: Req::SOURCE_CURRENT, ..Default::default() }, "SOURCE_CURRENT");
    assert!(r.success && r.message.is_empty(), "SOURCE_CURRENT: {} {:?}", r.success, r.message);
    assert_eq!(stamp_ns(&r.distances.header), *last_stamp, "SOURCE_CURRENT: stamped with the current poses");
    check_array(&robot, &r.distances, &pairs, last_poses, Expect::Computed, Some(true), "SOURCE_CURRENT");

    // SOURCE_LINK_POSES: every link at another configuration.
    let q_l = vec![-0.9, 0.4, 1.3, -0.6, 0.015];
    robot.assert_clear_of_contact(&q_l, "link poses query");
    let poses_l = robot.poses(&q_l);
    let link_names: Vec<String> = robot.scene.links().iter().map(|l| l.name.clone()).collect();
    let link_poses: Vec<Pose> = link_names.iter().map(|n| pose_msg(poses_l.get(n).unwrap())).collect();
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_LINK_POSES,
            link_names: link_names.clone(),
            link_poses: link_poses.clone(),
            ..Default::default()
        },
        "SOURCE_LINK_POSES",
    );
    assert!(r.success, "SOURCE_LINK_POSES: {}", r.message);
    check_array(&robot, &r.distances, &pairs, &poses_l, Expect::Computed, None, "SOURCE_LINK_POSES");

    // SOURCE_JOINT_POSITIONS: two joints given, the others at 0 (no /joint_states received).
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: vec!["j2".into(), "j1".into()],
            joint_positions: vec![1.2, -0.5],
            ..Default::default()
        },
        "SOURCE_JOINT_POSITIONS",
    );
    assert!(r.success, "SOURCE_JOINT_POSITIONS: {}", r.message);
    let mut q_j = vec![0.0; robot.dof()];
    let names = robot.scene.kinematics().unwrap().joint_names().to_vec();
    q_j[names.iter().position(|n| n == "j1").unwrap()] = -0.5;
    q_j[names.iter().position(|n| n == "j2").unwrap()] = 1.2;
    robot.assert_clear_of_contact(&q_j, "joint positions query");
    check_array(&robot, &r.distances, &pairs, &robot.poses(&q_j), Expect::Computed, None, "SOURCE_JOINT_POSITIONS");

    // A chosen subset, one pair given in the other order: answered in the order asked, each
    // pair named as the node monitors it.
    let chosen = [2usize, pairs.len() - 1, 0];
    let mut pa = Vec::new();
    let mut pb = Vec::new();
    for (k, &i) in chosen.iter().enumerate() {
        let (a, _, b, _) = robot.names(i);
        if k == 1 {
            pa.push(b);
            pb.push(a);
        } else {
            pa.push(a);
            pb.push(b);
        }
    }
    let r = ask(
        &peer,
        Req {
            pairs_a: pa.clone(),
            pairs_b: pb.clone(),
            source: Req::SOURCE_LINK_POSES,
            link_names,
            link_poses,
            ..Default::default()
        },
        "a subset of pairs",
    );
    assert!(r.success, "subset: {}", r.message);
    check_array(&robot, &r.distances, &chosen, &poses_l, Expect::Computed, None, "subset of pairs");

    // Refused requests: success false, a message naming the problem.
    let r = ask(
        &peer,
        Req { pairs_a: vec!["base_link".into()], pairs_b: vec!["no_such_link".into()], ..Default::default() },
        "an unknown pair",
    );
    assert!(!r.success, "an unknown pair was accepted: {r:?}");
    assert!(r.message.contains("\"no_such_link\""), "unknown pair: message does not name it: {}", r.message);
    for i in &pairs {
        let (a, _, b, _) = robot.names(*i);
        assert!(
            r.message.contains(&format!("{a}/{b}")),
            "unknown pair: message does not list the valid pair {a}/{b}: {}",
            r.message
        );
    }
    assert!(r.distances.pairs.is_empty(), "a refused request carries no distances");
    let r = ask(&peer, Req { source: 7, ..Default::default() }, "a bad source");
    assert!(!r.success && r.message.contains("unknown source 7"), "bad source: {r:?}");
    let r = ask(
        &peer,
        Req {
            pairs_a: vec!["base_link".into(), "wrist".into()],
            pairs_b: vec!["finger_left".into()],
            ..Default::default()
        },
        "pairs_a/pairs_b of different lengths",
    );
    assert!(
        !r.success && r.message.contains("pairs_a has 2") && r.message.contains("pairs_b has 1"),
        "pair lengths: {r:?}"
    );
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_LINK_POSES,
            link_names: vec!["wrist".into(), "forearm".into()],
            link_poses: vec![Pose::default()],
            ..Default::default()
        },
        "link_names/link_poses of different lengths",
    );
    assert!(
        !r.success && r.message.contains("link_names has 2") && r.message.contains("link_poses has 1"),
        "link pose lengths: {r:?}"
    );
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: vec!["j1".into()],
            joint_positions: vec![0.1, 0.2],
            ..Default::default()
        },
        "joint_names/joint_positions of different lengths",
    );
    assert!(
        !r.success && r.message.contains("joint_names has 1") && r.message.contains("joint_positions has 2"),
        "joint lengths: {r:?}"
    );

    // Still answering correctly after the refusals, and the refusals changed nothing.
    let r = ask(&peer, Req::default(), "SOURCE_CURRENT after the refused requests");
    assert!(r.success, "{}", r.message);
    assert_eq!(stamp_ns(&r.distances.header), *last_stamp);
    check_array(
        &robot,
        &r.distances,
        &pairs,
        last_poses,
        Expect::Computed,
        Some(true),
        "SOURCE_CURRENT after refusals",
    );

    peer.pump();
    let arrays_after = peer.received.len();
    let summary = node.shutdown();
    println!(
        "summary: {summary:?}; {checked} computed pairs checked on the topic, {arrays} arrays, {requests} requests"
    );
    assert_eq!(summary.tf_messages, configs.len() as u64, "tf messages counted by the node");
    assert_eq!(summary.rejected_transforms, 0);
    assert_eq!(summary.undecodable_messages, 0);
    assert!(summary.requests >= requests as u64, "the node counted {} requests, {requests} answered", summary.requests);
    // One array per /tf message (no staleness, so no timer republish; the queries publish
    // none), plus one when the latched /tf_static reached the node after the first /tf.
    assert_eq!(arrays_after as u64, summary.published, "arrays received (reliable) vs published");
    let first_twice = extra_static_array(&peer.received, sent[0].0);
    assert_eq!(summary.published, configs.len() as u64 + first_twice, "arrays published");
}

#[test]
fn in_process_query_service_cyclone_mapping() {
    let Some(iso) = isolated("values::in_process_query_service_cyclone_mapping") else { return };
    let robot = Robot::load();
    let (mut peer, node) = start_with_peer(&robot, in_process_config(iso.domain, 0.0, ServiceMapping::Cyclone, 1.0));
    let pairs = all_pairs(&robot);
    let q = vec![0.6, 1.1, 0.9, 0.3, 0.02];
    robot.assert_clear_of_contact(&q, "cyclone mapping");
    let poses = robot.poses(&q);
    let stamp = wall_ns();
    peer.publish(robot.tf(&poses, stamp, false));
    let at = peer.wait_computed(0, stamp, "the configuration");
    let m = peer.received[at].clone();
    check_array(&robot, &m, &pairs, &poses, Expect::Computed, Some(false), "topic");

    let client: Client<Req, Resp> = peer.client(
        ServiceMapping::Cyclone,
        "/link_distance_monitor/query_distances",
        ("link_distance_monitor", "QueryDistances"),
    );
    let r = peer.call(&client, Req::default(), "SOURCE_CURRENT (Cyclone mapping)");
    assert!(r.success, "{}", r.message);
    assert_eq!(stamp_ns(&r.distances.header), stamp);
    check_array(&robot, &r.distances, &pairs, &poses, Expect::Computed, Some(true), "SOURCE_CURRENT (Cyclone mapping)");
    let q_j = vec![-0.4, 0.8, -1.1, 1.0, 0.01];
    robot.assert_clear_of_contact(&q_j, "cyclone mapping joints");
    let names = robot.scene.kinematics().unwrap().joint_names().to_vec();
    let r = peer.call(
        &client,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: names,
            joint_positions: q_j.clone(),
            ..Default::default()
        },
        "SOURCE_JOINT_POSITIONS (Cyclone mapping)",
    );
    assert!(r.success, "{}", r.message);
    check_array(
        &robot,
        &r.distances,
        &pairs,
        &robot.poses(&q_j),
        Expect::Computed,
        None,
        "SOURCE_JOINT_POSITIONS (Cyclone mapping)",
    );
    let r = peer.call(&client, Req { source: 3, ..Default::default() }, "a bad source (Cyclone mapping)");
    assert!(!r.success && r.message.contains("unknown source 3"), "{r:?}");
    let summary = node.shutdown();
    assert!(summary.requests >= 3, "{summary:?}");
}
