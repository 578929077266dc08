//! `ros2 param set` against the running node, through its rcl_interfaces parameter services
//! (what the ros2 CLI calls): a live parameter is taken and applied by the node's loop, a
//! read-only one and a wrong type are refused with a reason, and `get` shows the new value.
//! A DDS test: it re-runs itself in a private network namespace (tests/dds_support).

mod dds_support;

use std::time::{Duration, Instant};

use dds_support::{isolated, ros_context, spinning_node, wait_for, NodeProcess};
use futures::FutureExt;
use ros2_client::qos::History;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, Parameter, ParameterValue, QosProfile, ServiceMapping, ServiceTypeName};

fn call<Req: ros2_client::Message + Clone + 'static, Resp: ros2_client::Message + 'static>(
    client: &ros2_client::service::Client<Req, Resp>,
    req: Req,
    what: &str,
) -> Resp {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let r = futures::executor::block_on(async {
            let id = client.async_send_request(req.clone()).await.map_err(|e| format!("{e:?}"))?;
            let fut = client.async_receive_response(id);
            futures::pin_mut!(fut);
            let timeout = futures_timer(Duration::from_secs(2));
            futures::pin_mut!(timeout);
            match futures::future::select(fut, timeout).await {
                futures::future::Either::Left((r, _)) => r.map_err(|e| format!("{e:?}")),
                futures::future::Either::Right(_) => Err("no response within 2 s".to_string()),
            }
        });
        match r {
            Ok(resp) => return resp,
            Err(e) if Instant::now() < deadline => {
                eprintln!("{what}: {e}; retrying");
                std::thread::sleep(Duration::from_millis(200));
            }
            Err(e) => panic!("{what}: no answer within 20 s: {e}"),
        }
    }
}

/// A future that completes after `d` (a thread, to stay executor-agnostic).
fn futures_timer(d: Duration) -> impl std::future::Future<Output = ()> {
    let (tx, rx) = futures::channel::oneshot::channel::<()>();
    std::thread::spawn(move || {
        std::thread::sleep(d);
        let _ = tx.send(());
    });
    async move {
        let _ = rx.await;
    }
}

#[test]
fn parameters_are_set_live_or_refused_with_a_reason() {
    let Some(_iso) = isolated("parameters_are_set_live_or_refused_with_a_reason") else { return };
    let mut node_proc = NodeProcess::spawn(&[
        "node",
        "--ros-args",
        "-p",
        "urdf_file:=robots/demo/demo_arm.urdf",
        "-p",
        "config_file:=config/demo_pairs.yaml",
        "-p",
        "warn_distance:=0.02",
    ]);
    node_proc.wait_ready(Duration::from_secs(30));
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "param_client");
    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 10 });
    let set = node
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/link_distance_monitor", "set_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            qos.clone(),
            qos.clone(),
        )
        .expect("set_parameters client");
    let get = node
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/link_distance_monitor", "get_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            qos.clone(),
            qos,
        )
        .expect("get_parameters client");
    futures::executor::block_on(async {
        for (what, w) in [
            ("set_parameters", set.wait_for_service(&node).boxed()),
            ("get_parameters", get.wait_for_service(&node).boxed()),
        ] {
            let timeout = futures_timer(Duration::from_secs(20));
            futures::pin_mut!(timeout);
            if let futures::future::Either::Right(_) = futures::future::select(w, timeout).await {
                panic!("the node's {what} service did not appear within 20 s");
            }
        }
    });
    let param = |name: &str, value: ParameterValue| Parameter { name: name.into(), value }.into();
    let resp = call(
        &set,
        SetParametersRequest {
            parameter: vec![
                param("warn_distance", ParameterValue::Double(0.08)),
                param("config_file", ParameterValue::String("other.yaml".into())),
                param("max_pose_age", ParameterValue::Double(-1.0)),
            ],
        },
        "set_parameters",
    );
    assert_eq!(resp.results.len(), 3, "{:?}", resp.results);
    assert!(resp.results[0].successful, "warn_distance refused: {}", resp.results[0].reason);
    assert!(!resp.results[1].successful, "config_file (read-only) was accepted");
    assert!(
        resp.results[1].reason.contains("config_file"),
        "reason does not name the parameter: {}",
        resp.results[1].reason
    );
    assert!(!resp.results[2].successful, "a negative max_pose_age was accepted");
    let got = call(
        &get,
        GetParametersRequest { names: vec!["warn_distance".into(), "config_file".into()] },
        "get_parameters",
    );
    let values: Vec<ParameterValue> = got.values.into_iter().map(ParameterValue::from).collect();
    assert_eq!(values[0], ParameterValue::Double(0.08));
    assert_eq!(values[1], ParameterValue::String("config/demo_pairs.yaml".into()));
    // The node's loop applied it (it logs each applied change).
    wait_for(Duration::from_secs(10), "the node to log the applied change", || {
        node_proc.stderr().contains("parameter warn_distance set to").then_some(())
    });
    node_proc.interrupt_and_check_exit(Duration::from_secs(10));
}
