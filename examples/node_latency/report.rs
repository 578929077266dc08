//! The Markdown report (`docs/node_latency.md`) of a set of runs.

use super::*;

pub(crate) fn machine() -> (String, usize, String) {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split_once(':')).map(|(_, v)| v.trim().to_string()))
        .unwrap_or_else(|| "unknown".into());
    let cores = cpuinfo.lines().filter(|l| l.starts_with("processor")).count();
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into());
    (model, cores, kernel)
}

pub(crate) fn utc_now() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem / 60 % 60, rem % 60)
}

pub(crate) fn fmt_us(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

pub(crate) fn q_row(name: &str, q: &Quantiles) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} |",
        q.n,
        fmt_us(q.p50),
        fmt_us(q.p90),
        fmt_us(q.p99),
        fmt_us(q.p999),
        fmt_us(q.max)
    )
}

pub(crate) fn node_row(l: &link_distance_monitor::ros::latency::LatencyStats) -> String {
    let us = |q: f64| l.quantile(q).as_secs_f64() * 1e6;
    format!(
        "| node-internal (receipt → distances published)¹ | {} | {} | {} | {} | {} | {} |",
        l.count(),
        fmt_us(us(0.5)),
        fmt_us(us(0.9)),
        fmt_us(us(0.99)),
        fmt_us(us(0.999)),
        fmt_us(us(1.0))
    )
}

pub(crate) fn run_section(r: &RunResult) -> String {
    let s = &r.spec;
    let mut o = String::new();
    let answered = r.sent_window - r.unanswered_window;
    o += &format!(
        "### {} — {:.0} Hz /tf, markers {}, {} s measured{}\n\n",
        s.label,
        s.rate,
        if s.markers { "on" } else { "off" },
        fmt_secs(s.measure.as_secs_f64()),
        if s.warmup.is_zero() {
            " from the first overload message (no warm-up)".to_string()
        } else {
            format!(" after {} s warm-up", fmt_secs(s.warmup.as_secs_f64()))
        }
    );
    o += "| latency (µs) | samples | p50 | p90 | p99 | p99.9 | max |\n|---|---:|---:|---:|---:|---:|---:|\n";
    o += &q_row("end-to-end (before /tf publish → distances received)", &r.e2e_us);
    o += "\n";
    o += &node_row(&r.node.latency);
    o += "\n";
    o += &q_row("compute (`compute_time` of the message)", &r.compute_us);
    o += "\n";
    o += &q_row("end-to-end − compute, per message", &r.e2e_minus_compute_us);
    o += "\n\n";
    let rate_sent = r.sent_window as f64 / r.window_wall_s;
    o += "| counts | |\n|---|---:|\n";
    o += &format!("| /tf sent in the window (achieved rate) | {} ({:.0} Hz) |\n", r.sent_window, rate_sent);
    o += &format!(
        "| … whose distances came back (by stamp) | {} ({:.2} %) |\n",
        answered,
        100.0 * answered as f64 / r.sent_window.max(1) as f64
    );
    o += &format!(
        "| … lost or coalesced | {} ({:.2} %) |\n",
        r.unanswered_window,
        100.0 * r.unanswered_window as f64 / r.sent_window.max(1) as f64
    );
    o += &format!(
        "| whole run: /tf sent / received by the node / distances published by the node / received by the harness | {} / {} / {} / {} |\n",
        r.sent_total, r.node.tf_messages, r.node.published, r.received_total
    );
    o += &format!(
        "| distances messages not matching a sent stamp (static-TF, watchdog or repeats) | {} |\n",
        r.unmatched_replies
    );
    o += &format!("| pairs per message (fewest with a distance) | {} ({}) |\n", r.pairs_per_msg, r.min_computed);
    o += &format!(
        "| rejected transforms / undecodable messages (node) | {} / {} |\n\n",
        r.node.rejected_transforms, r.node.undecodable_messages
    );
    let c = &r.cpu;
    let pct = |x: f64| 100.0 * x / r.window_wall_s;
    let per = |x: f64| if answered > 0 { x / answered as f64 * 1e6 } else { f64::NAN };
    o += "| CPU over the window | % of one core | µs CPU per answered update |\n|---|---:|---:|\n";
    o += &format!("| whole process (/proc/self/stat) | {:.1} | {} |\n", pct(c.process), fmt_us(per(c.process)));
    o += &format!(
        "| node: runtime threads (node task, its spinner) | {:.1} | {} |\n",
        pct(c.node_runtime),
        fmt_us(per(c.node_runtime))
    );
    o += &format!("| node: its DDS participant's threads | {:.1} | {} |\n", pct(c.node_dds), fmt_us(per(c.node_dds)));
    o += &format!("| node total | {:.1} | {} |\n", pct(c.node), fmt_us(per(c.node)));
    o += &format!(
        "| harness (publisher, receiver, its DDS participant) | {:.1} | {} |\n\n",
        pct(c.harness),
        fmt_us(per(c.harness))
    );
    o += &format!(
        "Machine over the window (all processes, /proc/stat): {:.1} % of all {} cores busy, of which this process {:.1} %; steal {:.1} %. Load average (1/5/15 min) before / after the run: {} / {}.\n\n",
        r.machine_busy_pct,
        machine().1,
        100.0 * c.process / r.window_wall_s / machine().1.max(1) as f64,
        r.machine_steal_pct,
        r.load_before,
        r.load_after
    );
    o
}

pub(crate) fn fmt_secs(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

pub(crate) fn report(args: &Args, runs: &[RunResult], config: &Path, tick: f64) -> String {
    let (model, cores, kernel) = machine();
    let cmdline: Vec<String> = std::env::args().skip(1).collect();
    let mut o = String::new();
    o += "# Node latency: /tf in, distances out\n\n";
    o += "Generated by `examples/node_latency/`; every figure below is measured by that run. Regenerate with\n\n";
    o += &format!(
        "```\ncargo run --release --example node_latency{}\n```\n\n",
        if cmdline.is_empty() { String::new() } else { format!(" -- {}", cmdline.join(" ")) }
    );
    o += &format!("- Date: {}\n", utc_now());
    o +=
        &format!("- Machine: {model}, {cores} cores (shared with other work: see the load averages), Linux {kernel}\n");
    o += &format!(
        "- Scene: `{}` ({} pairs per published message), rustc/profile: release; node parameters beyond the defaults: \
         publish_jacobians {}, publish_threshold {}\n",
        config.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        runs.first().map_or(0, |r| r.pairs_per_msg),
        args.publish_jacobians,
        args.publish_threshold.map_or("inf (every pair)".to_string(), |t| format!("{t} m"))
    );
    o += &format!(
        "- Setup: one process, in a private network namespace (only `lo`), loopback-only RustDDS participants (ros2-client 0.12 / RustDDS 0.15): \
         the node (`run_node` on a multi-threaded tokio runtime, `publish_rate: 0` = publish on every complete update, diagnostics {} Hz, \
         QoS as the node sets them: `/tf` reliable keep-last 100) and a harness participant that sends `/tf_static` once (fixed joints) and \
         `/tf` as robot_state_publisher does (one `TFMessage` per tick, one transform per movable joint, parent → child, from a smooth \
         joint trajectory through `Kinematics`, stamped with the send time), and receives the distances (reliable keep-last 1000).\n",
        args.diagnostics_rate
    );
    o += "- End-to-end latency: from just before `publish()` of a `/tf` message to the receipt of the `PairDistanceArray` whose `header.stamp` equals that message's stamp, for the messages sent in the measured window (warm-up excluded).\n";
    o += &format!("- CPU: utime + stime deltas over the window from `/proc/self/stat` and `/proc/self/task/*/stat` (clock tick {:.0} Hz, so ±{:.0} ms per thread); \"node\" threads are its tokio runtime threads and the DDS threads that appeared when it started.\n\n", tick, 1000.0 / tick);

    // Verdict.
    o += "## Result\n\n";
    let main_runs: Vec<&RunResult> = runs.iter().filter(|r| r.spec.group != "overload").collect();
    for group in ["markers on", "markers off"] {
        let g: Vec<&&RunResult> = main_runs.iter().filter(|r| r.spec.group == group).collect();
        if g.len() < 2 {
            continue;
        }
        let met = g.iter().filter(|r| r.e2e_us.p99 < 1000.0).count();
        let p99s: Vec<String> = g.iter().map(|r| fmt_us(r.e2e_us.p99)).collect();
        o += &format!(
            "- **{group}, {} runs**: end-to-end p99 per run {} µs — p99 < 1 ms met in **{met} of {}** runs.\n",
            g.len(),
            p99s.join(", "),
            g.len()
        );
    }
    for r in &main_runs {
        let met = r.e2e_us.p99 < 1000.0;
        o += &format!(
            "- **{}**: end-to-end p99 = {} µs (p50 {} µs) — the target p99 < 1 ms is **{}**; node-internal p99 = {} µs; {:.2} % of the updates lost or coalesced; node CPU {:.1} % of one core ({} µs per update).\n",
            r.spec.label,
            fmt_us(r.e2e_us.p99),
            fmt_us(r.e2e_us.p50),
            if met { "met" } else { "not met" },
            fmt_us(r.node.latency.quantile(0.99).as_secs_f64() * 1e6),
            100.0 * r.unanswered_window as f64 / r.sent_window.max(1) as f64,
            100.0 * r.cpu.node / r.window_wall_s,
            fmt_us(r.cpu.node / (r.sent_window - r.unanswered_window).max(1) as f64 * 1e6),
        );
    }
    if let Some(r) = main_runs.first() {
        let c = r.compute_us.p50;
        let n = r.node.latency.quantile(0.5).as_secs_f64() * 1e6;
        let e = r.e2e_us.p50;
        let dominant = if c >= (e - c) {
            "the distance computation dominates the median"
        } else {
            "the distance computation is the smaller part of the median: DDS delivery and the node's message handling dominate"
        };
        o += &format!(
            "- What dominates ({}; medians): compute {} µs of the {} µs end-to-end; the rest of the node's own path (TF update, message building, serialisation, `publish`) {} µs; DDS delivery both ways (e2e − node-internal, including deserialisation and thread wake-ups) {} µs. So {}. The tail (p99 and above) comes from scheduling: the cores are shared by the node, the harness, both participants' DDS threads and the other work on the machine (load averages below).\n",
            r.spec.label,
            fmt_us(c),
            fmt_us(e),
            fmt_us(n - c),
            fmt_us(e - n),
            dominant
        );
    }
    {
        let range = |v: Vec<f64>| -> String {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if v.is_empty() {
                "–".into()
            } else {
                format!("{lo:.0}–{hi:.0} %")
            }
        };
        let (ok, bad): (Vec<&&RunResult>, Vec<&&RunResult>) = main_runs.iter().partition(|r| r.e2e_us.p99 < 1000.0);
        if !ok.is_empty() && !bad.is_empty() {
            o += &format!(
                "- Tail against machine load: the {} main runs with p99 < 1 ms ran while the machine (all processes) was {} busy; the {} with p99 ≥ 1 ms while it was {} busy (this benchmark process itself: {}).\n",
                ok.len(),
                range(ok.iter().map(|r| r.machine_busy_pct).collect()),
                bad.len(),
                range(bad.iter().map(|r| r.machine_busy_pct).collect()),
                range(main_runs.iter().map(|r| 100.0 * r.cpu.process / r.window_wall_s / machine().1.max(1) as f64).collect()),
            );
        }
    }
    for r in runs.iter().filter(|r| r.spec.group == "overload") {
        let answered = r.sent_window - r.unanswered_window;
        o += &format!(
            "- **{}** ({:.0} Hz offered for {} s, {:.0} Hz achieved): no crash; {:.1} % of the /tf messages got their distances ({:.0} updates/s published), over the whole run {} were sent, {} taken by the node ({} never reached it: overwritten in the keep-last queues), {} published (the node takes every waiting /tf message and evaluates once: the rest are coalesced, not lost); end-to-end p50 {} µs, p99 {} µs; node-internal p50 {} µs.\n",
            r.spec.label,
            r.spec.rate,
            fmt_secs(r.spec.measure.as_secs_f64()),
            r.sent_window as f64 / r.window_wall_s,
            100.0 * answered as f64 / r.sent_window.max(1) as f64,
            answered as f64 / r.window_wall_s,
            r.sent_total,
            r.node.tf_messages,
            r.sent_total.saturating_sub(r.node.tf_messages),
            r.node.published,
            fmt_us(r.e2e_us.p50),
            fmt_us(r.e2e_us.p99),
            fmt_us(r.node.latency.quantile(0.5).as_secs_f64() * 1e6),
        );
    }
    o += "\n¹ Node-internal figures come from `NodeSummary.latency`, which records every published update of the run (priming and warm-up included; it cannot be split) from the DDS reception stamp of the `/tf` sample (or, when the middleware gives none, the instant the node's stream yielded it) to just after the distances `publish()` returned (before the markers are built and published).\n\n";
    o += "## Summary of the runs (in the order run)\n\n";
    o += "| run | /tf Hz | e2e p50 µs | e2e p99 µs | e2e p99.9 µs | e2e max µs | e2e > 1 ms | node-internal p99 µs | compute p50 µs | answered | node CPU % of a core | machine busy % (this process %) | load avg before |\n";
    o += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
    for r in runs {
        let answered = r.sent_window - r.unanswered_window;
        o += &format!(
            "| {} | {:.0} | {} | {} | {} | {} | {:.2} % | {} | {} | {:.2} % | {:.1} | {:.0} ({:.0}) | {} |\n",
            r.spec.label,
            r.sent_window as f64 / r.window_wall_s,
            fmt_us(r.e2e_us.p50),
            fmt_us(r.e2e_us.p99),
            fmt_us(r.e2e_us.p999),
            fmt_us(r.e2e_us.max),
            100.0 * r.over_1ms as f64 / answered.max(1) as f64,
            fmt_us(r.node.latency.quantile(0.99).as_secs_f64() * 1e6),
            fmt_us(r.compute_us.p50),
            100.0 * answered as f64 / r.sent_window.max(1) as f64,
            100.0 * r.cpu.node / r.window_wall_s,
            r.machine_busy_pct,
            100.0 * r.cpu.process / r.window_wall_s / machine().1.max(1) as f64,
            r.load_before
        );
    }
    o += "\n## Runs\n\n";
    for r in runs {
        o += &run_section(r);
    }
    o
}
