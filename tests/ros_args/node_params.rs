//! The node's parameters (`NodeParams`), and the parser under random input.

use super::*;

#[test]
fn defaults_follow_query_params() {
    let q = link_distance_monitor::geometry::QueryParams::default();
    let p = NodeParams::default();
    assert_eq!(
        (p.eps, p.max_descent_steps, p.max_swap_iterations),
        (q.eps, i64::from(q.max_descent_steps), i64::from(q.max_swap_iterations))
    );
    assert_eq!(p.query_params(), q);
    let p = NodeParams::from_overrides(&[
        ("eps".into(), ParamValue::Double(1e-9)),
        ("max_swap_iterations".into(), ParamValue::Integer(7)),
    ])
    .unwrap();
    let qp = p.query_params();
    assert_eq!((qp.eps, qp.max_swap_iterations, qp.max_descent_steps), (1e-9, 7, q.max_descent_steps));
}

#[test]
fn descriptors_cover_every_parameter_with_matching_types() {
    let d = NodeParams::descriptors();
    let names: Vec<&str> = d.iter().map(|d| d.name).collect();
    assert_eq!(names, NodeParams::list());
    assert_eq!(names.len(), 23);
    let defaults = NodeParams::default();
    for desc in &d {
        assert!(!desc.description.is_empty(), "{}", desc.name);
        assert_eq!(desc.default.param_type(), desc.param_type, "{}", desc.name);
        assert_eq!(defaults.get(desc.name), Some(desc.default.clone()));
    }
    let ro: Vec<&str> = d.iter().filter(|d| d.read_only).map(|d| d.name).collect();
    assert!(ro.contains(&"urdf_file") && ro.contains(&"tf_topic") && !ro.contains(&"publish_rate"), "{ro:?}");
    // Rows are chosen at start: under /tf input they decide whether /joint_states is read.
    assert!(ro.contains(&"publish_jacobians") && !defaults.publish_jacobians, "{ro:?}");
    assert_eq!(NodeParams::default().get("nope"), None);
}

#[test]
fn from_overrides_checks_names_types_and_values() {
    let e = NodeParams::from_overrides(&[("publish_rat".into(), ParamValue::Double(1.0))]).unwrap_err();
    assert!(matches!(&e, ParamError::Unknown { name, .. } if name == "publish_rat"));
    assert!(e.to_string().contains("publish_rate") && e.to_string().contains("use_sim_time"), "{e}");

    let e = NodeParams::from_overrides(&[("use_joint_states".into(), ParamValue::String("yes".into()))]).unwrap_err();
    assert_eq!(
        e,
        ParamError::WrongType {
            name: "use_joint_states".into(),
            expected: ParamType::Bool,
            got: ParamType::String,
            value: "'yes'".into()
        }
    );
    assert!(
        e.to_string().contains("use_joint_states")
            && e.to_string().contains("bool")
            && e.to_string().contains("string")
    );

    // Integer for double: accepted when exact, refused beyond 2^53.
    assert_eq!(
        NodeParams::from_overrides(&[("warn_distance".into(), ParamValue::Integer(2))]).unwrap().warn_distance,
        2.0
    );
    assert!(matches!(
        NodeParams::from_overrides(&[("warn_distance".into(), ParamValue::Integer(1 << 60))]),
        Err(ParamError::WrongType { .. })
    ));
    // Double for integer is refused (rclcpp does too).
    assert!(matches!(
        NodeParams::from_overrides(&[("max_descent_steps".into(), ParamValue::Double(5.0))]),
        Err(ParamError::WrongType { .. })
    ));

    for (name, value, needle) in [
        ("publish_rate", ParamValue::Double(-1.0), "publish_rate"),
        ("diagnostics_rate", ParamValue::Double(0.0), "> 0"),
        ("eps", ParamValue::Double(f64::NAN), "finite"),
        ("max_descent_steps", ParamValue::Integer(0), "1 .. 4294967295"),
        ("max_swap_iterations", ParamValue::Integer(1 << 33), "max_swap_iterations"),
        ("tf_topic", ParamValue::String("tf topic".into()), "tf topic"),
        ("joint_states_topic", ParamValue::String(String::new()), "joint_states_topic"),
    ] {
        let e = NodeParams::from_overrides(&[(name.into(), value)]).unwrap_err();
        assert!(matches!(e, ParamError::Invalid { .. }), "{name}: {e:?}");
        assert!(e.to_string().contains(needle), "{name}: {e}");
    }

    // Standard parameters from ROS tooling are kept aside, never an error.
    let p = NodeParams::from_overrides(&[
        ("use_sim_time".into(), ParamValue::Bool(true)),
        ("start_type_description_service".into(), ParamValue::Bool(false)),
        ("qos_overrides./tf.subscription.depth".into(), ParamValue::Integer(100)),
    ])
    .unwrap();
    assert!(p.use_sim_time);
    assert_eq!(p.ignored.len(), 2);
}

#[test]
fn set_is_type_checked_read_only_aware_and_atomic() {
    let mut p = NodeParams::default();
    p.set("publish_rate", ParamValue::Double(15.0)).unwrap();
    assert_eq!(p.get("publish_rate"), Some(ParamValue::Double(15.0)));
    p.set("publish_rate", ParamValue::Integer(3)).unwrap();
    assert_eq!(p.publish_rate, 3.0);
    assert_eq!(
        p.set("urdf_file", ParamValue::String("x".into())),
        Err(ParamError::ReadOnly { name: "urdf_file".into() })
    );
    assert!(p.set("marker_max_distance", ParamValue::Double(0.0)).is_err());
    assert_eq!(p.marker_max_distance, 0.5, "a refused set changes nothing");
    assert!(matches!(p.set("warm_start", ParamValue::Integer(1)), Err(ParamError::WrongType { .. })));
    assert!(matches!(p.set("nope", ParamValue::Bool(true)), Err(ParamError::Unknown { .. })));
}

#[test]
fn config_file_is_required_at_start_up() {
    let e = NodeParams::default().require_config_file().unwrap_err();
    assert!(e.to_string().contains("config_file"), "{e}");
    let p = NodeParams::from_overrides(&[("config_file".into(), ParamValue::String("/c.yaml".into()))]).unwrap();
    assert_eq!(p.require_config_file().unwrap(), Path::new("/c.yaml"));
}

#[test]
fn ros2_client_conversions_round_trip() {
    use ros2_client::ParameterValue as R;
    let values = [
        ParamValue::Bool(true),
        ParamValue::Integer(-3),
        ParamValue::Double(0.25),
        ParamValue::String("s".into()),
        ParamValue::ByteArray(vec![1, 2]),
        ParamValue::BoolArray(vec![false]),
        ParamValue::IntegerArray(vec![4]),
        ParamValue::DoubleArray(vec![0.5]),
        ParamValue::StringArray(vec!["a".into()]),
    ];
    for v in &values {
        let r = R::from(v);
        assert_eq!(
            r.to_parameter_type() as u8,
            v.param_type() as u8 + 1,
            "{v:?}: rcl_interfaces type ids are ours + 1 (NOT_SET = 0)"
        );
        assert_eq!(&ParamValue::try_from(&r).unwrap(), v);
    }
    assert_eq!(ParamValue::try_from(&R::NotSet), Err(ParamError::NotSet));
    let d = &NodeParams::descriptors()[0];
    let rd = ros2_client::parameters::ParameterDescriptor::from(d);
    assert_eq!((rd.name.as_str(), rd.read_only, rd.description.as_str()), (d.name, d.read_only, d.description));
}

// ---------------------------------------------------------------- robustness

pub(crate) fn arg_strategy() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("--ros-args".to_owned()),
        Just("--".to_owned()),
        Just("-r".to_owned()),
        Just("-p".to_owned()),
        Just("--params-file".to_owned()),
        Just("--log-level".to_owned()),
        Just("-e".to_owned()),
        Just("--enable-rosout-logs".to_owned()),
        "[a-z_~/:=.*{}\\[\\]0-9\"' ,-]{0,16}",
        any::<String>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_argv_never_panics(argv in prop::collection::vec(arg_strategy(), 0..12)) {
        if let Ok(a) = RosArgs::parse(&argv) {
            // Everything downstream of a successful parse must not panic either.
            if let Ok(node) = a.node_identity("n", "/") {
                let _ = a.remap_topic(&node, "/tf");
                let _ = a.resolve_topic(&node, "~/x");
                if let Ok(o) = a.parameter_overrides(&node.fqn) {
                    let _ = NodeParams::from_overrides(&o);
                }
            }
            // Non-ROS arguments come back in their original order.
            let mut it = argv.iter();
            for p in &a.program_args {
                prop_assert!(it.any(|x| x == p));
            }
        }
    }

    #[test]
    fn arbitrary_params_file_never_panics(text in "([a-z/*_]{0,6}(:|: |:\n  |- |\n|  |\\[|\\]|, |&a |\\*a|'|\"|#|---\n|ros__parameters)){0,20}") {
        let path = write_temp("fuzz.yaml", &text);
        if let Ok(a) = RosArgs::parse(["--ros-args", "--params-file", &path.display().to_string()]) {
            let _ = a.parameter_overrides("/a/b");
        }
        let _ = std::fs::remove_file(path);
    }
}
