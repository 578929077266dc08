//! The ros2-client peer: `/tf_static` and `/tf` as robot_state_publisher sends them, the distances
//! reader and the query client.

use super::*;

pub(crate) fn tf_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth })
}

pub(crate) fn latched_qos() -> QosProfile {
    QosProfile::publisher_default().durability(Durability::TransientLocal).history(History::KeepLast { depth: 10 })
}

/// The Rust peer: publishes TF, reads distances (and diagnostics), calls services.
pub(crate) struct Peer {
    pub(crate) _ctx: Context,
    pub(crate) node: Node,
    pub(crate) tf: Publisher<TFMessage>,
    pub(crate) tf_static: Publisher<TFMessage>,
    pub(crate) distances: Subscription<PairDistanceArray>,
    /// Every array read so far, in order.
    pub(crate) received: Vec<PairDistanceArray>,
    /// Async runtime for service calls (timeouts).
    pub(crate) rt: tokio::runtime::Runtime,
}

impl Peer {
    pub(crate) fn new(tf_topic: &str, distances_topic: &str, tf_depth: usize) -> Peer {
        let ctx = ros_context();
        let mut node = spinning_node(&ctx, "ldm_test_peer");
        let tf_t = node
            .create_topic(&topic_name(tf_topic), message_type("tf2_msgs/msg/TFMessage"), &tf_qos(tf_depth))
            .expect("tf topic");
        let st_t = node
            .create_topic(&topic_name("/tf_static"), message_type("tf2_msgs/msg/TFMessage"), &latched_qos())
            .expect("tf_static topic");
        let d_t = node
            .create_topic(
                &topic_name(distances_topic),
                message_type("link_distance_monitor/msg/PairDistanceArray"),
                &tf_qos(1000),
            )
            .expect("distances topic");
        let tf = node.create_publisher::<TFMessage>(&tf_t, None).expect("tf publisher");
        let tf_static = node.create_publisher::<TFMessage>(&st_t, None).expect("tf_static publisher");
        let distances = node.create_subscription::<PairDistanceArray>(&d_t, None).expect("distances subscription");
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
        Peer { _ctx: ctx, node, tf, tf_static, distances, received: Vec::new(), rt }
    }

    pub(crate) fn wait_node_matched(&self) {
        wait_subscribers(&self.node, &self.tf, 1, MATCH_TIMEOUT, "the peer's /tf publisher (the node's TF reader)");
        wait_subscribers(&self.node, &self.tf_static, 1, MATCH_TIMEOUT, "the peer's /tf_static publisher");
        wait_publishers(
            &self.node,
            &self.distances,
            1,
            MATCH_TIMEOUT,
            "the peer's distances reader (the node's writer)",
        );
    }

    pub(crate) fn publish(&self, m: TFMessage) {
        self.tf.publish(m).unwrap_or_else(|e| panic!("publish /tf: {e:?}"));
    }

    /// Moves every array available into `received`; returns how many arrived.
    pub(crate) fn pump(&mut self) -> usize {
        let mut n = 0;
        loop {
            match self.distances.take() {
                Ok(Some((m, _))) => {
                    self.received.push(m);
                    n += 1;
                }
                Ok(None) => return n,
                Err(e) => panic!("the node's distances did not decode: {e:?}"),
            }
        }
    }

    /// Waits until an array received at index >= `from` satisfies `f`; returns its index.
    pub(crate) fn wait_array(
        &mut self,
        from: usize,
        what: &str,
        timeout: Duration,
        f: impl Fn(&PairDistanceArray) -> bool,
    ) -> usize {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump();
            if let Some(k) = self.received.iter().enumerate().skip(from).find(|(_, m)| f(m)).map(|(k, _)| k) {
                return k;
            }
            if Instant::now() > deadline {
                let stamps: Vec<i64> = self.received.iter().skip(from).map(|m| stamp_ns(&m.header)).collect();
                panic!(
                    "timeout ({timeout:?}) waiting for {what}; {} array(s) since, stamps {stamps:?}",
                    self.received.len() - from
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits for the array stamped `stamp` with every pair computed.
    pub(crate) fn wait_computed(&mut self, from: usize, stamp: i64, what: &str) -> usize {
        self.wait_array(
            from,
            &format!("a distances array stamped {stamp} ({what}) with every pair computed"),
            DATA_TIMEOUT,
            |m| stamp_ns(&m.header) == stamp && m.pairs.iter().all(|p| p.has_distance()),
        )
    }

    pub(crate) fn client<Q: Message + Clone + 'static, R: Message + 'static>(
        &mut self,
        mapping: ServiceMapping,
        service: &str,
        ty: (&str, &str),
    ) -> Client<Q, R> {
        let qos =
            QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 });
        let c = self
            .node
            .create_client::<Q, R>(mapping, &topic_name(service), &ServiceTypeName::new(ty.0, ty.1), qos.clone(), qos)
            .unwrap_or_else(|e| panic!("client of {service}: {e:?}"));
        let node = &self.node;
        wait_for_service(node, &c, &self.rt, MATCH_TIMEOUT, &format!("{service} ({mapping:?} mapping)"));
        c
    }

    /// Calls the service, resending (the same request) when no response comes within 3 s: the
    /// server may match our response reader a little after we matched it.
    pub(crate) fn call<Q: Message + Clone + 'static, R: Message + 'static>(
        &self,
        c: &Client<Q, R>,
        req: Q,
        what: &str,
    ) -> R {
        let mut last = String::new();
        for _ in 0..5 {
            match self.rt.block_on(async {
                tokio::time::timeout(Duration::from_secs(3), c.async_call_service(req.clone())).await
            }) {
                Ok(Ok(r)) => return r,
                Ok(Err(e)) => last = format!("{e:?}"),
                Err(_) => last = "no response within 3 s".into(),
            }
        }
        panic!("no response to {what} after 5 attempts: {last}");
    }
}
