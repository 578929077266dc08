//! Bounded waits, and ros2-client participants, topics and services for the tests.

use super::*;

/// Polls `f` until it returns `Some` or `timeout` passes; then panics naming `what`.
pub fn wait_for<T>(timeout: Duration, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return v;
        }
        if Instant::now() > deadline {
            panic!("timeout ({timeout:?}) waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

// ---------------------------------------------------------------- ros2-client

/// A loopback-only ros2-client context on `ROS_DOMAIN_ID` (set by [`isolated`]).
pub fn ros_context() -> Context {
    assert_isolated("a RustDDS participant");
    let domain: u16 = std::env::var("ROS_DOMAIN_ID").expect("ROS_DOMAIN_ID").parse().expect("ROS_DOMAIN_ID");
    let dp = DomainParticipantBuilder::new(domain)
        .with_only_networks([IpAddr::from([127, 0, 0, 1])])
        .build()
        .expect("create the loopback-only DomainParticipant");
    Context::from_domain_participant(dp).expect("ros2-client context")
}

/// A node of `ctx` (no parameter services) with its spinner running on a thread: discovery and
/// the match counts need it.
pub fn spinning_node(ctx: &Context, name: &str) -> Node {
    let mut node = ctx
        .new_node(
            NodeName::new("/", name).expect("node name"),
            NodeOptions::new().enable_rosout(false).start_parameter_services(false),
        )
        .expect("create node");
    let spinner = node.spinner().expect("spinner");
    std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    node
}

/// `pkg/msg/Type` → ros2-client's type name.
pub fn message_type(type_name: &str) -> MessageTypeName {
    let parts: Vec<&str> = type_name.split('/').collect();
    assert_eq!(parts.len(), 3, "type name {type_name:?} is not pkg/msg/Type");
    MessageTypeName::new(parts[0], parts[2])
}

/// An absolute ROS topic name (`/tf`, `/link_distance_monitor/distances`).
pub fn topic_name(absolute: &str) -> Name {
    let (ns, base) = absolute.rsplit_once('/').expect("absolute topic name");
    Name::new(if ns.is_empty() { "/" } else { ns }, base).expect("topic name")
}

/// Waits until `publisher` has at least `n` matched subscriptions.
pub fn wait_subscribers<M: serde::Serialize>(
    node: &Node,
    publisher: &Publisher<M>,
    n: usize,
    timeout: Duration,
    what: &str,
) {
    wait_for(timeout, &format!("{n} subscription(s) matching {what}"), || {
        (publisher.get_subscription_count(node) >= n).then_some(())
    });
}

/// Waits until `subscription` has at least `n` matched publishers.
pub fn wait_publishers<M: 'static>(
    node: &Node,
    subscription: &Subscription<M>,
    n: usize,
    timeout: Duration,
    what: &str,
) {
    wait_for(timeout, &format!("{n} publisher(s) matching {what}"), || {
        (subscription.get_publisher_count(node) >= n).then_some(())
    });
}

/// Waits until `client`'s service is matched both ways, within `timeout`.
///
/// Why not one `Client::wait_for_service`: ros2-client 0.12 reads the match state once, then
/// wakes only on a graph event declaring a *new* remote entity. When the server's endpoints were
/// discovered before the client existed (a test that waited for topics first), its match comes
/// with no such event and the wait never ends (seen in CI: 20 s timeout while matched). Short
/// waits in a loop re-read the state each time.
pub fn wait_for_service<Q: Message + 'static, R: Message + 'static>(
    node: &Node,
    client: &Client<Q, R>,
    rt: &tokio::runtime::Runtime,
    timeout: Duration,
    what: &str,
) {
    let deadline = Instant::now() + timeout;
    while rt
        .block_on(async { tokio::time::timeout(Duration::from_millis(250), client.wait_for_service(node)).await })
        .is_err()
    {
        assert!(Instant::now() < deadline, "timeout ({timeout:?}) waiting for the service {what} to be matched");
    }
}

/// Next sample of `subscription` (decode errors are returned as `Err`), within `timeout`.
pub fn take_within<M: 'static + serde::de::DeserializeOwned>(
    subscription: &Subscription<M>,
    timeout: Duration,
    what: &str,
) -> Result<M, String> {
    wait_for(timeout, what, || match subscription.take() {
        Ok(Some((m, _info))) => Some(Ok(m)),
        Ok(None) => None,
        Err(e) => Some(Err(format!("{e:?}"))),
    })
}

/// A value of the node's `/diagnostics` summary status (the status named `...: summary`).
pub fn summary_value(d: &link_distance_monitor::msgs::DiagnosticArray, key: &str) -> Option<String> {
    d.status
        .iter()
        .find(|s| s.name.ends_with(": summary"))?
        .values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.clone())
}
