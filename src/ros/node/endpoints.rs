//! Everything the node reads and writes on DDS: its topics, subscriptions, publishers and the
//! query service, created in one place with one error mapping.

use ros2_client::{Message, Name, Node, Publisher, QosProfile, Server, ServiceTypeName, Subscription};
use rustdds::Topic;

use super::{NodeConfig, NodeError};
use crate::msgs::{
    Clock, DiagnosticArray, JointState, MarkerArray, PairDistanceArray, QueryDistancesRequest, QueryDistancesResponse,
    RosMessage, StringMsg, TFMessage,
};
use crate::ros::dds::{qos, type_name};

macro_rules! impl_message {
    ($($t:ty),*) => { $(impl Message for $t {})* };
}
impl_message!(
    TFMessage,
    JointState,
    StringMsg,
    Clock,
    PairDistanceArray,
    MarkerArray,
    DiagnosticArray,
    QueryDistancesRequest,
    QueryDistancesResponse
);

/// The node's DDS endpoints. The optional subscriptions exist only when their input is used:
/// `/joint_states` with `use_joint_states` (or `publish_jacobians`, for velocities), the robot description without `urdf_file`, `/clock`
/// with `use_sim_time`.
pub(super) struct Endpoints {
    pub tf: Subscription<TFMessage>,
    pub tf_static: Subscription<TFMessage>,
    pub joint_states: Option<Subscription<JointState>>,
    pub robot_description: Option<Subscription<StringMsg>>,
    pub clock: Option<Subscription<Clock>>,
    pub distances: Publisher<PairDistanceArray>,
    pub markers: Publisher<MarkerArray>,
    pub diagnostics: Publisher<DiagnosticArray>,
    pub query: Server<QueryDistancesRequest, QueryDistancesResponse>,
}

/// What a failed creation of `what` called `name` becomes.
pub(super) fn create_err<'a, E: std::fmt::Display>(
    what: &'static str,
    name: &'a str,
) -> impl FnOnce(E) -> NodeError + 'a {
    move |e| NodeError::Create { what, name: name.to_string(), message: e.to_string() }
}

fn name(full: &str) -> Result<Name, NodeError> {
    Name::parse(full).map_err(|e| NodeError::Create {
        what: "topic name",
        name: full.into(),
        message: format!("{e:?}"),
    })
}

fn topic<M: RosMessage>(node: &Node, full: &str, qos: &QosProfile) -> Result<Topic, NodeError> {
    node.create_topic(&name(full)?, type_name::<M>(), qos).map_err(create_err("topic", full))
}

fn subscribe<M: RosMessage + 'static>(
    node: &mut Node,
    full: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, NodeError> {
    let t = topic::<M>(node, full, &qos)?;
    node.create_subscription::<M>(&t, None).map_err(create_err("subscription", full))
}

/// A subscription to `full` when `wanted`. The topic is created either way, so that a bad name
/// fails the start whatever the parameters say.
fn subscribe_if<M: RosMessage + 'static>(
    node: &mut Node,
    full: &str,
    qos: QosProfile,
    wanted: bool,
) -> Result<Option<Subscription<M>>, NodeError> {
    if wanted {
        return subscribe(node, full, qos).map(Some);
    }
    topic::<M>(node, full, &qos)?;
    Ok(None)
}

fn advertise<M: RosMessage>(node: &mut Node, full: &str, qos: QosProfile) -> Result<Publisher<M>, NodeError> {
    let t = topic::<M>(node, full, &qos)?;
    node.create_publisher::<M>(&t, None).map_err(create_err("publisher", full))
}

impl Endpoints {
    /// Creates every endpoint of the node under the names of `cfg.topics`.
    pub fn create(node: &mut Node, cfg: &NodeConfig) -> Result<Endpoints, NodeError> {
        let t = &cfg.topics;
        let p = &cfg.params;
        let tf = subscribe(node, &t.tf, qos(true, false, 100))?;
        let tf_static = subscribe(node, &t.tf_static, qos(true, true, 100))?;
        let joint_states =
            subscribe_if(node, &t.joint_states, qos(true, false, 100), p.use_joint_states || p.publish_jacobians)?;
        let robot_description = subscribe_if(node, &t.robot_description, qos(true, true, 1), cfg.urdf_file.is_none())?;
        let clock = subscribe_if(node, &t.clock, qos(false, false, 10), p.use_sim_time)?;
        let distances = advertise(node, &t.distances, qos(true, false, 10))?;
        let markers = advertise(node, &t.markers, qos(true, false, 10))?;
        let diagnostics = advertise(node, &t.diagnostics, qos(true, false, 10))?;
        let service_qos = qos(true, false, 10);
        let query = node
            .create_server::<QueryDistancesRequest, QueryDistancesResponse>(
                cfg.service_mapping,
                &name(&t.query_service)?,
                &ServiceTypeName::new("link_distance_monitor", "QueryDistances"),
                service_qos.clone(),
                service_qos,
            )
            .map_err(create_err("service", &t.query_service))?;
        Ok(Endpoints { tf, tf_static, joint_states, robot_description, clock, distances, markers, diagnostics, query })
    }
}
