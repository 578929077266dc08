//! Issue 10, item 12: oversized `query_distances` requests (1e5 pairs; a 1 MB pair name) against
//! the node binary, over DDS from a ros2-client (RustDDS) client. Each must get a clear error
//! reply naming the limit, within a generous bound; the name must not come back (or go to the
//! log) whole; and the same client, and a new one, must still get answers afterwards.
//!
//! Every test runs in its own network namespace (tests/dds_support, docs/testing_dds.md).

mod dds_support;

use std::time::Duration;

use dds_support::*;
use link_distance_monitor::msgs::{QueryDistancesRequest as Req, QueryDistancesResponse as Resp};
use ros2_client::qos::{Durability, History};
use ros2_client::{Client, Node, QosProfile, ServiceMapping, ServiceTypeName};

const SERVICE: &str = "/link_distance_monitor/query_distances";
const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
/// What the issue waited before calling it a hang: an oversized request must be answered
/// within this (its refusal is immediate; the bound is generous for a loaded machine).
const REPLY_TIMEOUT: Duration = Duration::from_secs(15);

fn client(node: &mut Node, rt: &tokio::runtime::Runtime) -> Client<Req, Resp> {
    let qos = QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 });
    let c = node
        .create_client::<Req, Resp>(
            ServiceMapping::Enhanced,
            &topic_name(SERVICE),
            &ServiceTypeName::new("link_distance_monitor", "QueryDistances"),
            qos.clone(),
            qos,
        )
        .expect("query_distances client");
    rt.block_on(async { tokio::time::timeout(MATCH_TIMEOUT, c.wait_for_service(node)).await })
        .unwrap_or_else(|_| panic!("timeout ({MATCH_TIMEOUT:?}) waiting for the service {SERVICE}"));
    c
}

/// The first call of a client, resent while the server may still be matching our reply reader
/// (a request sent before that match is answered into the void).
fn first_call(rt: &tokio::runtime::Runtime, c: &Client<Req, Resp>, req: Req) -> Resp {
    for _ in 0..10 {
        if let Ok(Ok(r)) = rt.block_on(async { tokio::time::timeout(Duration::from_secs(2), c.async_call_service(req.clone())).await }) {
            return r;
        }
    }
    panic!("no response to the first request of a client after 10 attempts of 2 s");
}

/// One call, no resend: the reply must come within [`REPLY_TIMEOUT`].
fn call(rt: &tokio::runtime::Runtime, c: &Client<Req, Resp>, req: Req, what: &str) -> Resp {
    match rt.block_on(async { tokio::time::timeout(REPLY_TIMEOUT, c.async_call_service(req)).await }) {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => panic!("{what}: the call failed: {e:?}"),
        Err(_) => panic!("{what}: no reply within {REPLY_TIMEOUT:?}"),
    }
}

fn one_pair(a: &str, b: &str, n: usize) -> Req {
    Req { pairs_a: vec![a.to_string(); n], pairs_b: vec![b.to_string(); n], source: Req::SOURCE_CURRENT, ..Default::default() }
}

#[test]
fn bug_oversized_query_never_answered_and_client_stuck() {
    let Some(_iso) = isolated("bug_oversized_query_never_answered_and_client_stuck") else { return };
    let mut node = NodeProcess::spawn(&[
        "node",
        "--ros-args",
        "-p",
        "urdf_file:=robots/demo/demo_arm.urdf",
        "-p",
        "config_file:=config/demo_pairs.yaml",
    ]);
    node.wait_ready(Duration::from_secs(120));
    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "issue10_query_client");
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
    let c = client(&mut peer, &rt);

    // Every monitored pair (no poses yet: each says why it has no distance).
    let all = first_call(&rt, &c, Req { source: Req::SOURCE_CURRENT, ..Default::default() });
    assert!(all.success, "all pairs: {}", all.message);
    let monitored = all.distances.pairs.len();
    assert!(monitored > 0, "the demo monitors pairs");
    let (a, b) = (all.distances.pairs[0].body_a.clone(), all.distances.pairs[0].body_b.clone());
    let r = call(&rt, &c, one_pair(&a, &b, 1), "one pair");
    assert!(r.success && r.distances.pairs.len() == 1, "one pair {a}/{b}: {} {}", r.success, r.message);

    // 1e5 pairs (a valid pair repeated): refused, naming the limit.
    let r = call(&rt, &c, one_pair(&a, &b, 100_000), "a request for 1e5 pairs");
    assert!(!r.success, "a request for 1e5 pairs was accepted ({} pairs answered)", r.distances.pairs.len());
    assert!(r.message.contains("100000 pairs") && r.message.contains("at most"), "1e5 pairs: {}", r.message);
    assert!(r.distances.pairs.is_empty());

    // A 1 MB name: refused, the name cut short with the count of bytes left out.
    let huge = "n".repeat(1 << 20);
    let r = call(&rt, &c, one_pair(&huge, &b, 1), "a request with a 1 MB pair name");
    assert!(!r.success, "a 1 MB pair name was accepted");
    assert!(r.message.contains("bytes") && r.message.contains("at most"), "1 MB name: {}", r.message);
    assert!(r.message.len() < 4096, "the reply echoes {} bytes of message", r.message.len());
    assert!(r.message.contains("left out"), "the name is not marked as cut: {}", r.message);

    // 1 MB names in the other lists too.
    let r = call(
        &rt,
        &c,
        Req { source: Req::SOURCE_JOINT_POSITIONS, joint_names: vec![huge.clone()], joint_positions: vec![0.0], ..Default::default() },
        "a joint name of 1 MB",
    );
    assert!(!r.success && r.message.len() < 4096 && r.message.contains("left out"), "1 MB joint name: {}", &r.message[..r.message.len().min(300)]);

    // The same client is still answered, and so is a new one.
    let r = call(&rt, &c, one_pair(&b, &a, 3), "the same client after the oversized requests");
    assert!(r.success && r.distances.pairs.len() == 3, "after: {} {}", r.success, r.message);
    let c2 = client(&mut peer, &rt);
    let r = first_call(&rt, &c2, Req { source: Req::SOURCE_CURRENT, ..Default::default() });
    assert!(r.success && r.distances.pairs.len() == monitored, "a new client: {} {}", r.success, r.message);

    // The log never got a name whole.
    node.assert_running("after the oversized requests");
    let stderr = node.stderr();
    let longest = stderr.lines().map(str::len).max().unwrap_or(0);
    assert!(longest < 8192, "the node logged a line of {longest} bytes");
    assert!(stderr.contains("request refused"), "the refusals are logged:\n{stderr}");
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
