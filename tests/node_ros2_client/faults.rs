//! Item 4: faults (the publisher stops, pose and clock jumps, a 10 kHz burst, malformed payloads).

use super::*;

#[test]
fn fault_publisher_stops_pairs_go_stale_then_fresh() {
    let Some(iso) = isolated("faults::fault_publisher_stops_pairs_go_stale_then_fresh") else { return };
    let robot = Robot::load();
    let (mut peer, mut node) =
        start_with_peer(&robot, in_process_config(iso.domain, MAX_POSE_AGE, ServiceMapping::Enhanced, 1.0));
    let pairs = all_pairs(&robot);
    assert!(
        pairs.iter().any(|&i| !robot.pair_moves(i)) && pairs.iter().any(|&i| robot.pair_moves(i)),
        "the demo has pairs with and without /tf"
    );
    let q = vec![0.3, 0.5, 0.7, 0.2, 0.01];
    robot.assert_clear_of_contact(&q, "stale");
    let poses = robot.poses(&q);

    // Fresh poses at 50 Hz (as robot_state_publisher would), until a computed array arrives.
    let publish_until_fresh = |peer: &mut Peer, what: &str| -> (usize, i64) {
        let from = peer.received.len();
        let mut stamps = Vec::new();
        let deadline = Instant::now() + DATA_TIMEOUT;
        loop {
            let s = wall_ns();
            stamps.push(s);
            peer.publish(robot.tf(&poses, s, false));
            std::thread::sleep(Duration::from_millis(20));
            peer.pump();
            if let Some(k) = (from..peer.received.len()).find(|&k| {
                let m = &peer.received[k];
                stamps.contains(&stamp_ns(&m.header)) && m.pairs.iter().all(|p| p.has_distance())
            }) {
                return (k, *stamps.last().unwrap());
            }
            assert!(Instant::now() < deadline, "timeout ({DATA_TIMEOUT:?}) waiting for a fully computed array {what}");
        }
    };
    let (k, _) = publish_until_fresh(&mut peer, "at the start");
    let m = peer.received[k].clone();
    check_array(&robot, &m, &pairs, &poses, Expect::Computed, None, "fresh poses");

    // The publisher stops: the node must say so on its own, stamped with the last poses.
    let last_sent = {
        let s = wall_ns();
        peer.publish(robot.tf(&poses, s, false));
        s
    };
    let from = peer.received.len();
    // Wait for the stale array stamped with `last_sent`: on a loaded machine the checks above can
    // take longer than max_pose_age, and the node then rightly reports the previous poses stale
    // before `last_sent` arrives (this test failed so, twice, under load).
    let at = peer.wait_array(
        from,
        "an array stamped with the last poses sent, the pairs that use /tf STATUS_POSE_STALE (the node's own \
         timer, max_pose_age 0.3 s)",
        DATA_TIMEOUT,
        |m| stamp_ns(&m.header) == last_sent && m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE),
    );
    let stale = peer.received[at].clone();
    let computed = check_array(&robot, &stale, &pairs, &poses, Expect::Stale, None, "stale array");
    assert!(computed >= 1, "pairs without /tf stay computed while the others are stale");
    // It keeps saying so (republish on the timer), and never makes up a distance.
    let at2 = peer.wait_array(at + 1, "a second stale array", DATA_TIMEOUT, |m| {
        m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE)
    });
    for m in &peer.received[at..=at2] {
        check_array(&robot, m, &pairs, &poses, Expect::Stale, None, "stale arrays");
    }
    node.assert_running("while the poses are stale");

    // Poses resume: fresh distances again, warm-started or not (stale pairs lose their warm start).
    let (k, _) = publish_until_fresh(&mut peer, "after the poses resumed");
    let m = peer.received[k].clone();
    check_array(&robot, &m, &pairs, &poses, Expect::Computed, None, "after resuming");

    // The publisher's clock runs 10 s ahead: its poses' age cannot be told, so the pairs that
    // use /tf are stale with a negative pose_age (the lead), never computed as if fresh.
    let future = wall_ns() + 10_000_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&poses, future, false));
    let at =
        peer.wait_array(from, "the array of poses stamped 10 s ahead", DATA_TIMEOUT, |m| stamp_ns(&m.header) == future);
    let ahead = peer.received[at].clone();
    assert_eq!(ahead.pairs.len(), pairs.len());
    for (p, &i) in ahead.pairs.iter().zip(&pairs) {
        let ctx = format!("poses 10 s ahead: pair {} / {}", p.body_a, p.body_b);
        if robot.pair_moves(i) {
            assert_eq!(p.status, PairDistance::STATUS_POSE_STALE, "{ctx}: {p:?}");
            // Beyond the default max_future_stamp (2 s), less than the 10 s lead at sending.
            assert!(p.pose_age < -2.0 && p.pose_age > -10.0, "{ctx}: pose_age {}", p.pose_age);
            check_not_computed(p, &ctx);
        } else {
            check_computed(&robot, p, i, &poses, &ctx);
            assert_eq!(p.pose_age, 0.0, "{ctx}: uses no /tf transform, yet pose_age {}", p.pose_age);
        }
    }
    peer.pump();
    let stale_arrays =
        peer.received.iter().filter(|m| m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE)).count();
    let summary = node.shutdown();
    println!("summary: {summary:?}; {} arrays received, {stale_arrays} stale", peer.received.len());
    assert!(stale_arrays >= 2, "stale arrays: {stale_arrays}");
    assert!(summary.published >= peer.received.len() as u64, "published {summary:?}, received {}", peer.received.len());
    assert_eq!(summary.rejected_transforms, 0, "{summary:?}");
    assert_eq!(summary.undecodable_messages, 0, "{summary:?}");
}

#[test]
fn fault_big_jump_clock_jump_back_and_out_of_order() {
    let Some(iso) = isolated("faults::fault_big_jump_clock_jump_back_and_out_of_order") else { return };
    let robot = Robot::load();
    // max_pose_age 0: no timer republish, so the one array after a message is that message's.
    // max_future_stamp 0: the publisher's clock runs 60 s ahead, and that is what this test
    // wants answered (poses stamped ahead go stale by default: see
    // fault_publisher_stops_pairs_go_stale_then_fresh).
    let mut cfg = in_process_config(iso.domain, 0.0, ServiceMapping::Enhanced, 1.0);
    cfg.params.max_future_stamp = 0.0;
    let (mut peer, node) = start_with_peer(&robot, cfg);
    let pairs = all_pairs(&robot);
    let configs = configurations(&robot);
    let (qa, qb, qc, qd) = (&configs[0].1, &configs[4].1, &configs[6].1, &configs[7].1);
    let (pa, pb, pc, pd) = (robot.poses(qa), robot.poses(qb), robot.poses(qc), robot.poses(qd));
    // The publisher's clock runs 60 s ahead, then jumps back by 30 s.
    let ahead = wall_ns() + 60_000_000_000;
    let s_a = ahead;
    peer.publish(robot.tf(&pa, s_a, false));
    let at = peer.wait_computed(0, s_a, "A, clock 60 s ahead");
    check_array(&robot, &peer.received[at].clone(), &pairs, &pa, Expect::Computed, Some(false), "A");

    // Big discontinuity and clock jump back by 30 s at once: B must be taken and computed.
    let s_b = ahead - 30_000_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&pb, s_b, false));
    let at = peer.wait_computed(from, s_b, "B, clock jumped back 30 s, far from A");
    check_array(&robot, &peer.received[at].clone(), &pairs, &pb, Expect::Computed, Some(true), "B after the jump");

    // Small out-of-order: C is 0.5 s older than B. In the same message, one transform of an
    // unrelated frame that is new, so the node evaluates (and publishes) right after taking
    // the message: the array must still be B's (stamp and values).
    let s_c = s_b - 500_000_000;
    let mut mixed = robot.tf(&pc, s_c, false);
    let n_old = mixed.transforms.len();
    mixed.transforms.push(transform(
        FIXED,
        "ldm_test_unrelated_frame",
        &Isometry3::translation(0.0, 0.0, 2.0),
        s_b + 1_000_000,
    ));
    let from = peer.received.len();
    peer.publish(mixed);
    let at = peer.wait_array(from, "the array after the out-of-order message", DATA_TIMEOUT, |_| true);
    let after_c = peer.received[at].clone();
    assert_eq!(stamp_ns(&after_c.header), s_b, "after the out-of-order message, the poses are still B's (stamp)");
    check_array(
        &robot,
        &after_c,
        &pairs,
        &pb,
        Expect::Computed,
        Some(true),
        "after the out-of-order C (last good pose B stays)",
    );
    // The query of the current poses agrees.
    let client: Client<Req, Resp> = peer.client(
        ServiceMapping::Enhanced,
        "/link_distance_monitor/query_distances",
        ("link_distance_monitor", "QueryDistances"),
    );
    let r = peer.call(&client, Req::default(), "SOURCE_CURRENT after the out-of-order message");
    assert!(r.success, "{}", r.message);
    assert_eq!(stamp_ns(&r.distances.header), s_b, "SOURCE_CURRENT: still B's poses");
    check_array(&robot, &r.distances, &pairs, &pb, Expect::Computed, None, "SOURCE_CURRENT after C");

    // Newer than B: taken, answered correctly.
    let s_d = s_b + 100_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&pd, s_d, false));
    let at = peer.wait_computed(from, s_d, "D, newer than B");
    check_array(&robot, &peer.received[at].clone(), &pairs, &pd, Expect::Computed, Some(true), "D");

    // No array ever carried C's stamp; every array is A's, B's or D's poses.
    peer.pump();
    for (i, m) in peer.received.iter().enumerate() {
        let s = stamp_ns(&m.header);
        let poses = match s {
            _ if s == s_a => &pa,
            _ if s == s_b => &pb,
            _ if s == s_d => &pd,
            _ => panic!("array {i} stamped {s}: not A ({s_a}), B ({s_b}) or D ({s_d}) (C was {s_c})"),
        };
        check_array(&robot, m, &pairs, poses, Expect::Computed, None, &format!("array {i}"));
    }
    let summary = node.shutdown();
    println!("summary: {summary:?}");
    assert_eq!(summary.tf_messages, 4, "{summary:?}");
    assert_eq!(peer.received.len() as u64, summary.published, "arrays received (reliable) vs published");
    let first_twice = extra_static_array(&peer.received, s_a);
    assert_eq!(summary.published, 4 + first_twice, "one array per message (A, B, after C, D): {summary:?}");
    assert_eq!(summary.rejected_transforms, n_old as u64, "every transform of C dropped as out of order: {summary:?}");
    assert_eq!(summary.undecodable_messages, 0, "{summary:?}");
}

/// A different serde layout under TFMessage's DDS type name: one byte.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct OneByte {
    pub(crate) b: u8,
}
impl Message for OneByte {}

/// Raw CDR bytes (a fixed-size array is serialized without a length): 12 bytes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Raw12([u8; 12]);
impl Message for Raw12 {}

#[test]
fn fault_10khz_burst_and_malformed_payloads() {
    let Some(iso) = isolated("faults::fault_10khz_burst_and_malformed_payloads") else { return };
    let robot = Robot::load();
    let pairs = all_pairs(&robot);
    // A publisher history deep enough for the burst (the node's reader keeps 100).
    let mut peer = Peer::new("/tf", "/link_distance_monitor/distances", 20_000);
    peer.tf_static.publish(robot.tf(&robot.poses(&vec![0.0; robot.dof()]), 0, true)).expect("publish /tf_static");
    // max_pose_age 0: however far behind the node falls, no pose is judged stale.
    let mut node = InProcessNode::start(in_process_config(iso.domain, 0.0, ServiceMapping::Enhanced, 5.0));
    node.wait_matched(&peer);
    let diag_t = peer
        .node
        .create_topic(&topic_name("/diagnostics"), message_type("diagnostic_msgs/msg/DiagnosticArray"), &tf_qos(100))
        .expect("diagnostics topic");
    let diag = peer.node.create_subscription::<DiagnosticArray>(&diag_t, None).expect("diagnostics subscription");
    wait_publishers(&peer.node, &diag, 1, MATCH_TIMEOUT, "the node's /diagnostics");

    // ---- burst: 10 000 messages at 10 kHz, a smooth walk, stamps strictly increasing.
    let n: usize = 10_000;
    let base = wall_ns();
    let q_of = |i: usize| -> Vec<f64> {
        let t = i as f64 / n as f64;
        vec![0.3 + 0.3 * t, 0.5 - 0.2 * t, 0.7 + 0.4 * t, 0.2 + t, 0.01 + 0.01 * t]
    };
    let q_last = q_of(n - 1);
    robot.assert_clear_of_contact(&q_last, "end of the burst");
    let start = Instant::now();
    let mut write_errors = 0;
    for i in 0..n {
        let due = start + Duration::from_micros(100 * i as u64);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        let poses = robot.poses(&q_of(i));
        if peer.tf.publish(robot.tf(&poses, base + i as i64 * 100_000, false)).is_err() {
            write_errors += 1;
        }
        if i % 500 == 0 {
            peer.pump();
        }
    }
    let burst_time = start.elapsed();
    let s_last = base + (n as i64 - 1) * 100_000;
    let at = peer.wait_array(
        0,
        &format!("the array of the burst's last configuration (stamp {s_last})"),
        Duration::from_secs(30),
        |m| stamp_ns(&m.header) == s_last,
    );
    let last = peer.received[at].clone();
    check_array(&robot, &last, &pairs, &robot.poses(&q_last), Expect::Computed, None, "last burst configuration");
    let burst_arrays = peer.received.len();
    println!(
        "burst: {n} messages written in {burst_time:?} ({:.0} Hz), {write_errors} write errors, {burst_arrays} arrays received by the peer",
        n as f64 / burst_time.as_secs_f64()
    );
    // Every array of the burst is one configuration sent (stamp); a sample of them (the
    // oracle is slow) equals the oracle there.
    for (i, m) in peer.received.iter().enumerate() {
        let k = (stamp_ns(&m.header) - base) / 100_000;
        assert!(
            (0..n as i64).contains(&k) && base + k * 100_000 == stamp_ns(&m.header),
            "array {i}: stamp {} is no burst message's",
            stamp_ns(&m.header)
        );
    }
    let sample = (peer.received.len() / 40).max(1);
    for (i, m) in peer.received.iter().enumerate().step_by(sample) {
        let k = (stamp_ns(&m.header) - base) / 100_000;
        assert!(
            (0..n as i64).contains(&k) && base + k * 100_000 == stamp_ns(&m.header),
            "array {i}: stamp {} is no burst message's",
            stamp_ns(&m.header)
        );
        check_array(
            &robot,
            m,
            &pairs,
            &robot.poses(&q_of(k as usize)),
            Expect::Computed,
            None,
            &format!("burst array {i}"),
        );
    }
    node.assert_running("after the burst");

    // ---- malformed payloads under TFMessage's DDS type name, from another participant.
    let gctx = ros_context();
    let mut gnode = spinning_node(&gctx, "ldm_test_garbage");
    let gt = gnode
        .create_topic(&topic_name("/tf"), message_type("tf2_msgs/msg/TFMessage"), &tf_qos(100))
        .expect("garbage topic");
    let one: Publisher<OneByte> = gnode.create_publisher(&gt, None).expect("one-byte publisher");
    let raw: Publisher<Raw12> = gnode.create_publisher(&gt, None).expect("raw publisher");
    wait_subscribers(&gnode, &one, 1, MATCH_TIMEOUT, "the one-byte /tf publisher (the node's TF reader)");
    wait_subscribers(&gnode, &raw, 1, MATCH_TIMEOUT, "the raw /tf publisher (the node's TF reader)");
    let undecodable_before = {
        let mut v = None;
        let t0 = Instant::now();
        while v.is_none() && t0.elapsed() < DATA_TIMEOUT {
            if let Ok(Some((d, _))) = diag.take() {
                v = summary_value(&d, "undecodable_messages");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        v.expect("the node's diagnostics summary has undecodable_messages").parse::<u64>().expect("a count")
    };
    assert_eq!(undecodable_before, 0, "undecodable messages before any was sent");
    let garbage: [[u8; 12]; 3] = [
        [0xff, 0xff, 0xff, 0xff, 1, 2, 3, 4, 5, 6, 7, 8], // 2^32-1 transforms in 8 bytes
        [1, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0],             // one transform, cut in its stamp
        [1, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0].map(|b| b ^ 0x80), // nonsense counts
    ];
    one.publish(OneByte { b: 7 }).expect("publish one byte");
    for g in garbage {
        raw.publish(Raw12(g)).expect("publish raw bytes");
    }
    let sent_garbage = 1 + garbage.len() as u64;
    // The node counts them (its /diagnostics summary says so).
    let counted = wait_for(
        DATA_TIMEOUT,
        &format!("the node's /diagnostics to count {sent_garbage} undecodable messages"),
        || {
            while let Ok(Some((d, _))) = diag.take() {
                if let Some(v) = summary_value(&d, "undecodable_messages") {
                    let v: u64 = v.parse().expect("a count");
                    if v >= sent_garbage {
                        return Some(v);
                    }
                }
            }
            None
        },
    );
    assert_eq!(counted, sent_garbage, "undecodable messages counted");
    node.assert_running("after malformed payloads");

    // Still working: a new configuration, answered correctly.
    let q = vec![-0.4, 0.8, -1.1, 1.0, 0.0];
    robot.assert_clear_of_contact(&q, "after garbage");
    let poses = robot.poses(&q);
    let s = base + n as i64 * 100_000 + 1_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&poses, s, false));
    let at = peer.wait_computed(from, s, "after malformed payloads");
    check_array(
        &robot,
        &peer.received[at].clone(),
        &pairs,
        &poses,
        Expect::Computed,
        Some(true),
        "after malformed payloads",
    );

    let summary = node.shutdown();
    println!("summary: {summary:?}");
    // Sane: every message counted once at most, the garbage counted exactly.
    assert_eq!(summary.undecodable_messages, sent_garbage, "{summary:?}");
    assert!(
        summary.tf_messages > sent_garbage + 1 && summary.tf_messages <= n as u64 + sent_garbage + 1,
        "tf messages {summary:?}"
    );
    assert_eq!(summary.rejected_transforms, 0, "{summary:?}");
    let valid = summary.tf_messages - sent_garbage;
    // No staleness, so no timer republish: at most one array per valid /tf message taken (the
    // node may take several waiting messages before one evaluation), plus one if the latched
    // /tf_static came after the first /tf (see extra_static_array).
    assert!(summary.published <= valid + 1, "more arrays published than /tf messages taken: {summary:?}");
    assert!(summary.published >= burst_arrays as u64, "published {summary:?}, the peer received {burst_arrays}");
    println!(
        "the node took {valid} of {} valid /tf messages ({:.1} %) and published {} arrays",
        n + 1,
        100.0 * valid as f64 / (n + 1) as f64,
        summary.published
    );
}
