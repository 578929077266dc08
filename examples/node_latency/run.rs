//! One run: a node in this process, a /tf publisher and a distances receiver on their own threads,
//! and the latencies and CPU time measured between them.

use super::*;

/// Per-thread CPU ticks, the process's ticks and when they were read.
type CpuSnapshot = (HashMap<u32, (String, u64)>, u64, Instant);

#[derive(Clone, Debug)]
pub(crate) struct RunSpec {
    pub(crate) label: String,
    /// "markers on", "markers off" or "overload".
    pub(crate) group: &'static str,
    pub(crate) rate: f64,
    pub(crate) warmup: Duration,
    pub(crate) measure: Duration,
    pub(crate) markers: bool,
    pub(crate) domain: u16,
}

/// One received distances message.
pub(crate) struct Reply {
    pub(crate) stamp: i64,
    pub(crate) at: Instant,
    pub(crate) compute_s: f64,
    pub(crate) computed: usize,
    pub(crate) pairs: usize,
}

pub(crate) struct RunResult {
    pub(crate) spec: RunSpec,
    /// /tf messages sent in all, and in the measured window.
    pub(crate) sent_total: u64,
    pub(crate) sent_window: u64,
    pub(crate) window_wall_s: f64,
    /// Distances messages the harness received in all.
    pub(crate) received_total: u64,
    /// End-to-end latencies (µs) of the window's /tf messages whose distances arrived.
    pub(crate) e2e_us: Quantiles,
    /// Compute time (µs) of those distances messages.
    pub(crate) compute_us: Quantiles,
    /// e2e − compute (µs), per message: transport both ways plus the node's overhead.
    pub(crate) e2e_minus_compute_us: Quantiles,
    /// Answered window messages with an end-to-end latency above 1 ms.
    pub(crate) over_1ms: u64,
    /// Window /tf messages with no distances message of their stamp.
    pub(crate) unanswered_window: u64,
    /// Distances messages whose stamp matched no /tf message sent, or repeated one.
    pub(crate) unmatched_replies: u64,
    /// Pairs per message / computed pairs per message (minimum over the window).
    pub(crate) pairs_per_msg: usize,
    pub(crate) min_computed: usize,
    pub(crate) node: NodeSummary,
    pub(crate) cpu: Cpu,
    /// Machine-wide over the window: busy and steal, % of all cores.
    pub(crate) machine_busy_pct: f64,
    pub(crate) machine_steal_pct: f64,
    /// (send time since the run's start in s, end-to-end µs and compute µs if answered).
    pub(crate) samples: Vec<(f64, Option<(f64, f64)>)>,
    pub(crate) load_before: String,
    pub(crate) load_after: String,
}

pub(crate) fn topic_name(full: &str) -> Result<Name, String> {
    Name::parse(full).map_err(|e| format!("topic name {full:?}: {e:?}"))
}

pub(crate) fn wall_ns() -> i64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0)
}

/// Waits (polling) until `f` holds, or fails naming `what`.
pub(crate) fn wait_until(timeout: Duration, what: &str, mut f: impl FnMut() -> bool) -> Result<(), String> {
    let deadline = Instant::now() + timeout;
    while !f() {
        if Instant::now() > deadline {
            return Err(format!("timeout ({timeout:?}) waiting for {what}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

pub(crate) fn node_config(spec: &RunSpec, urdf: &Path, config: &Path, args: &Args) -> NodeConfig {
    NodeConfig {
        node_name: "link_distance_monitor".into(),
        namespace: "/".into(),
        domain_id: spec.domain,
        discovery: DiscoveryScope::Localhost,
        service_mapping: ServiceMapping::Enhanced,
        topics: Topics {
            tf: TF.into(),
            tf_static: TF_STATIC.into(),
            joint_states: "/joint_states".into(),
            robot_description: "/robot_description".into(),
            clock: "/clock".into(),
            distances: DISTANCES.into(),
            markers: "/link_distance_monitor/markers".into(),
            diagnostics: "/diagnostics".into(),
            query_service: "/link_distance_monitor/query_distances".into(),
        },
        urdf_file: Some(urdf.to_path_buf()),
        config_file: config.to_path_buf(),
        params: NodeParams {
            publish_markers: spec.markers,
            marker_hulls: true,
            warn_distance: 0.05,
            diagnostics_rate: args.diagnostics_rate,
            publish_jacobians: args.publish_jacobians,
            publish_threshold: args.publish_threshold.unwrap_or(f64::INFINITY),
            ..NodeParams::default()
        },
        log_level: LogLevel::Info,
        declared_parameters: Vec::new(),
        print_status: false,
    }
}

/// The /tf publisher: one message per tick at `period_ns` (changeable while running), stamped
/// with the send time; returns (stamp, instant just before publish) of every message.
pub(crate) fn publisher_thread(
    robot: Arc<Robot>,
    tf_pub: Publisher<TFMessage>,
    period_ns: Arc<AtomicU64>,
    sent: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Result<Vec<(i64, Instant)>, String>> {
    std::thread::Builder::new()
        .name("bench-pub".into())
        .spawn(move || {
            let mut log = Vec::with_capacity(1 << 16);
            let t0 = wall_ns();
            let mut last_stamp = 0i64;
            let mut cur = 0u64;
            let mut base = Instant::now();
            let mut k = 0u32;
            let mut publish_errors = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let p = period_ns.load(Ordering::Relaxed);
                if p != cur {
                    cur = p;
                    base = Instant::now();
                    k = 0;
                }
                let period = Duration::from_nanos(cur);
                let deadline = base + period * k;
                let now = Instant::now();
                if now < deadline {
                    std::thread::sleep(deadline - now);
                } else if now - deadline > period {
                    // Late by more than a tick: skip the missed ticks (a timer would), no burst.
                    base = now;
                    k = 0;
                }
                k += 1;
                let stamp = wall_ns().max(last_stamp + 1);
                last_stamp = stamp;
                let q = robot.q((stamp - t0) as f64 * 1e-9);
                let msg = robot.transforms(&robot.movable, &q, Time::from_nanos(stamp))?;
                let before = Instant::now();
                match tf_pub.publish(msg) {
                    Ok(()) => {
                        log.push((stamp, before));
                        sent.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => {
                        publish_errors += 1;
                        if publish_errors == 1 || publish_errors.is_multiple_of(1000) {
                            eprintln!("node_latency: publishing /tf failed ({publish_errors} so far): {e:?}");
                        }
                    }
                }
            }
            Ok(log)
        })
        .expect("spawn the /tf publisher thread")
}

/// The distances receiver: records every message with its arrival time until `stop` fires.
pub(crate) fn receiver_thread(
    sub: Subscription<PairDistanceArray>,
    received: Arc<AtomicU64>,
    stop: tokio::sync::oneshot::Receiver<()>,
) -> std::thread::JoinHandle<Result<Vec<Reply>, String>> {
    std::thread::Builder::new()
        .name("bench-rx".into())
        .spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|e| format!("receiver runtime: {e}"))?;
            rt.block_on(async move {
                let mut replies = Vec::with_capacity(1 << 16);
                let stream = sub.async_stream();
                pin_mut!(stream);
                tokio::pin!(stop);
                loop {
                    tokio::select! {
                        biased;
                        m = stream.next() => {
                            let at = Instant::now();
                            match m {
                                Some(Ok((msg, _))) => {
                                    received.fetch_add(1, Ordering::Relaxed);
                                    replies.push(Reply {
                                        stamp: msg.header.stamp.as_nanos(),
                                        at,
                                        compute_s: msg.compute_time,
                                        computed: msg.pairs.iter().filter(|p| p.has_distance()).count(),
                                        pairs: msg.pairs.len(),
                                    });
                                }
                                Some(Err(e)) => eprintln!("node_latency: undecodable message on {DISTANCES}: {e:?}"),
                                None => return Err(format!("the {DISTANCES} stream ended")),
                            }
                        }
                        _ = &mut stop => break,
                    }
                }
                Ok(replies)
            })
        })
        .expect("spawn the distances receiver thread")
}

/// Waits for a thread's result on `rx`, bounded.
pub(crate) fn join_bounded<T>(rx: &mpsc::Receiver<T>, what: &str) -> Result<T, String> {
    rx.recv_timeout(STOP_TIMEOUT).map_err(|_| format!("timeout ({STOP_TIMEOUT:?}) waiting for {what}"))
}

pub(crate) fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

pub(crate) fn run_one(
    spec: &RunSpec,
    args: &Args,
    robot: &Arc<Robot>,
    urdf: &Path,
    config: &Path,
    tick: f64,
) -> Result<RunResult, String> {
    println!(
        "== {}: {:.0} Hz /tf, markers {}, warm-up {:.1} s, measured {:.1} s, domain {}",
        spec.label,
        spec.rate,
        if spec.markers { "on" } else { "off" },
        spec.warmup.as_secs_f64(),
        spec.measure.as_secs_f64(),
        spec.domain
    );
    let load_before = loadavg();
    // The harness participant: /tf and /tf_static publishers, distances subscription.
    let ctx = make_context(spec.domain, DiscoveryScope::Localhost).map_err(|e| e.to_string())?;
    let mut bench = ctx
        .new_node(
            NodeName::new("/", "node_latency_bench").map_err(|e| format!("{e:?}"))?,
            NodeOptions::new().enable_rosout(false).start_parameter_services(false),
        )
        .map_err(|e| format!("cannot create the harness node: {e:?}"))?;
    let tf_topic = bench
        .create_topic(&topic_name(TF)?, type_name::<TFMessage>(), &qos(true, false, 100))
        .map_err(|e| format!("topic {TF}: {e}"))?;
    let tf_static_topic = bench
        .create_topic(&topic_name(TF_STATIC)?, type_name::<TFMessage>(), &qos(true, true, 1))
        .map_err(|e| format!("topic {TF_STATIC}: {e}"))?;
    let dist_topic = bench
        .create_topic(&topic_name(DISTANCES)?, type_name::<PairDistanceArray>(), &qos(true, false, 1000))
        .map_err(|e| format!("topic {DISTANCES}: {e}"))?;
    let tf_pub = bench.create_publisher::<TFMessage>(&tf_topic, None).map_err(|e| format!("publisher {TF}: {e}"))?;
    let tf_static_pub = bench
        .create_publisher::<TFMessage>(&tf_static_topic, None)
        .map_err(|e| format!("publisher {TF_STATIC}: {e}"))?;
    let dist_sub = bench
        .create_subscription::<PairDistanceArray>(&dist_topic, None)
        .map_err(|e| format!("subscription {DISTANCES}: {e}"))?;
    let spinner = bench.spinner().map_err(|e| format!("harness spinner: {e}"))?;
    let (spin_done_tx, spin_done) = mpsc::channel();
    std::thread::Builder::new()
        .name("bench-spin".into())
        .spawn(move || {
            let _ = futures::executor::block_on(spinner.spin());
            let _ = spin_done_tx.send(());
        })
        .map_err(|e| format!("spawn the harness spinner: {e}"))?;

    // Threads that exist before the node starts belong to the harness.
    let harness_tids: HashSet<u32> = thread_times().into_keys().collect();

    // The node, on its own multi-threaded tokio runtime (its main future on "ldm-node-main").
    let cfg = node_config(spec, urdf, config, args);
    let (shutdown_tx, shutdown_rx) = tokio::sync::oneshot::channel::<()>();
    let (node_done_tx, node_done) = mpsc::channel();
    std::thread::Builder::new()
        .name("ldm-node-main".into())
        .spawn(move || {
            let r = tokio::runtime::Builder::new_multi_thread()
                .thread_name("ldm-node-rt")
                .enable_all()
                .build()
                .map_err(|e| format!("node runtime: {e}"))
                .and_then(|rt| {
                    rt.block_on(run_node(cfg, async {
                        let _ = shutdown_rx.await;
                    }))
                    .map_err(|e| format!("the node failed: {e}"))
                });
            let _ = node_done_tx.send(r);
        })
        .map_err(|e| format!("spawn the node thread: {e}"))?;

    let node_failed = |node_done: &mpsc::Receiver<Result<NodeSummary, String>>| -> Option<String> {
        match node_done.try_recv() {
            Ok(Err(e)) => Some(e),
            Ok(Ok(_)) => Some("the node stopped before the run".into()),
            Err(_) => None,
        }
    };
    let matched = wait_until(
        MATCH_TIMEOUT,
        &format!("the node's subscriptions to {TF} and {TF_STATIC} and its {DISTANCES} publisher to match the harness"),
        || {
            tf_pub.get_subscription_count(&bench) >= 1
                && tf_static_pub.get_subscription_count(&bench) >= 1
                && dist_sub.get_publisher_count(&bench) >= 1
        },
    );
    if let Err(e) = matched {
        let _ = shutdown_tx.send(());
        return Err(node_failed(&node_done).unwrap_or(e));
    }

    let received = Arc::new(AtomicU64::new(0));
    let (rx_stop_tx, rx_stop) = tokio::sync::oneshot::channel();
    let rx = receiver_thread(dist_sub, received.clone(), rx_stop);

    // /tf_static once (fixed joints; transient local), then /tf.
    let static_msg = robot.transforms(&robot.fixed, &robot.q(0.0), Time::from_nanos(wall_ns()))?;
    tf_static_pub.publish(static_msg).map_err(|e| format!("publishing {TF_STATIC}: {e:?}"))?;

    let sent = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let period_ns = Arc::new(AtomicU64::new((1e9 / args.rate) as u64));
    let publisher = publisher_thread(robot.clone(), tf_pub, period_ns.clone(), sent.clone(), stop.clone());

    // Priming at the base rate until the node answers.
    let primed = wait_until(
        FIRST_REPLY_TIMEOUT,
        &format!("the first PairDistanceArray on {DISTANCES} after {TF} started"),
        || received.load(Ordering::Relaxed) > 0,
    );
    if let Err(e) = primed {
        stop.store(true, Ordering::Relaxed);
        let _ = publisher.join();
        let _ = rx_stop_tx.send(());
        let _ = shutdown_tx.send(());
        return Err(node_failed(&node_done).unwrap_or(e));
    }
    period_ns.store((1e9 / spec.rate) as u64, Ordering::Relaxed);
    let run_start = Instant::now();
    let win_start = run_start + spec.warmup;
    let win_end = win_start + spec.measure;
    let total = (spec.warmup + spec.measure).as_secs_f64();

    let mut cpu_before: Option<CpuSnapshot> = None;
    let mut machine_before = None;
    if spec.warmup.is_zero() {
        cpu_before = Some((thread_times(), process_ticks().unwrap_or(0), Instant::now()));
        machine_before = machine_ticks();
    }
    let mut next_progress = run_start + Duration::from_secs(1);
    let (mut last_sent, mut last_recv) = (sent.load(Ordering::Relaxed), received.load(Ordering::Relaxed));
    loop {
        let now = Instant::now();
        if cpu_before.is_none() && now >= win_start {
            cpu_before = Some((thread_times(), process_ticks().unwrap_or(0), now));
            machine_before = machine_ticks();
        }
        if now >= win_end {
            break;
        }
        if now >= next_progress {
            let (s, r) = (sent.load(Ordering::Relaxed), received.load(Ordering::Relaxed));
            let el = (now - run_start).as_secs_f64();
            println!(
                "  {}: {:5.1}/{:.1} s{}: sent {s} (+{}), distances received {r} (+{})",
                spec.label,
                el,
                total,
                if now < win_start { " (warm-up)" } else { "" },
                s - last_sent,
                r - last_recv
            );
            (last_sent, last_recv) = (s, r);
            next_progress += Duration::from_secs(1);
        }
        if let Some(e) = node_failed(&node_done) {
            stop.store(true, Ordering::Relaxed);
            let _ = publisher.join();
            let _ = rx_stop_tx.send(());
            return Err(e);
        }
        let wake = [win_end, next_progress, if cpu_before.is_none() { win_start } else { win_end }]
            .into_iter()
            .min()
            .unwrap_or(win_end);
        std::thread::sleep(wake.saturating_duration_since(Instant::now()).min(Duration::from_millis(100)));
    }
    let cpu_after = (thread_times(), process_ticks().unwrap_or(0), Instant::now());
    let machine_after = machine_ticks();
    let (machine_busy_pct, machine_steal_pct) = match (machine_before, machine_after) {
        (Some((b0, t0, s0)), Some((b1, t1, s1))) if t1 > t0 => {
            let dt = (t1 - t0) as f64;
            (100.0 * (b1 - b0) as f64 / dt, 100.0 * (s1 - s0) as f64 / dt)
        }
        _ => (f64::NAN, f64::NAN),
    };
    stop.store(true, Ordering::Relaxed);
    let sent_log = publisher.join().map_err(|_| "the /tf publisher thread panicked".to_string())??;

    // Let the last answers arrive: until nothing came for DRAIN_QUIET (bounded).
    let drain_deadline = Instant::now() + DRAIN_TIMEOUT;
    let mut last = received.load(Ordering::Relaxed);
    let mut quiet_since = Instant::now();
    while Instant::now() < drain_deadline {
        std::thread::sleep(Duration::from_millis(20));
        let r = received.load(Ordering::Relaxed);
        if r != last {
            last = r;
            quiet_since = Instant::now();
        } else if quiet_since.elapsed() >= DRAIN_QUIET {
            break;
        }
    }
    let _ = rx_stop_tx.send(());
    let replies = rx.join().map_err(|_| "the distances receiver thread panicked".to_string())??;
    let _ = shutdown_tx.send(());
    let node = join_bounded(&node_done, "the node to stop after shutdown")??;
    bench.stop_spinner();
    if join_bounded(&spin_done, "the harness spinner to stop").is_err() {
        eprintln!("node_latency: the harness spinner did not stop within {STOP_TIMEOUT:?}; going on");
    }
    let load_after = loadavg();

    // Match by stamp.
    let (cb, pb, t_cpu0) = cpu_before.ok_or("the measurement window never started")?;
    let (ca, pa, t_cpu1) = cpu_after;
    let window_wall = (t_cpu1 - t_cpu0).as_secs_f64();
    let mut cpu = classify_cpu(&cb, &ca, &harness_tids, tick);
    cpu.process = pa.saturating_sub(pb) as f64 / tick;

    let sent_stamps: HashMap<i64, Instant> = sent_log.iter().copied().collect();
    let mut first_reply: HashMap<i64, &Reply> = HashMap::with_capacity(replies.len());
    let mut unmatched = 0u64;
    for r in &replies {
        if !sent_stamps.contains_key(&r.stamp) || first_reply.contains_key(&r.stamp) {
            unmatched += 1;
        } else {
            first_reply.insert(r.stamp, r);
        }
    }
    let (mut e2e, mut comp, mut e2e_c) = (Vec::new(), Vec::new(), Vec::<f64>::new());
    let mut sent_window = 0u64;
    let mut unanswered = 0u64;
    let (mut pairs_per_msg, mut min_computed) = (0usize, usize::MAX);
    let mut samples = Vec::new();
    for (stamp, at) in &sent_log {
        if *at < t_cpu0 || *at >= t_cpu1 {
            continue;
        }
        sent_window += 1;
        match first_reply.get(stamp) {
            Some(r) => {
                let us = (r.at - *at).as_secs_f64() * 1e6;
                e2e.push(us);
                comp.push(r.compute_s * 1e6);
                e2e_c.push(us - r.compute_s * 1e6);
                samples.push(((*at - run_start).as_secs_f64(), Some((us, r.compute_s * 1e6))));
                pairs_per_msg = pairs_per_msg.max(r.pairs);
                min_computed = min_computed.min(r.computed);
            }
            None => {
                unanswered += 1;
                samples.push(((*at - run_start).as_secs_f64(), None));
            }
        }
    }
    if e2e.is_empty() {
        return Err(format!("{}: no /tf message of the measured window got its distances back", spec.label));
    }
    Ok(RunResult {
        spec: spec.clone(),
        sent_total: sent_log.len() as u64,
        sent_window,
        window_wall_s: window_wall,
        received_total: replies.len() as u64,
        over_1ms: e2e.iter().filter(|&&v| v > 1000.0).count() as u64,
        e2e_us: quantiles(e2e),
        compute_us: quantiles(comp),
        e2e_minus_compute_us: quantiles(e2e_c),
        unanswered_window: unanswered,
        unmatched_replies: unmatched,
        pairs_per_msg,
        min_computed,
        node,
        cpu,
        machine_busy_pct,
        machine_steal_pct,
        samples,
        load_before,
        load_after,
    })
}
