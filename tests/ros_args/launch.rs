//! Command lines as launch_ros and `ros2 run` write them.

use super::*;

/// The file `_create_params_file_from_dict` writes for
/// `parameters=[{'urdf_file': ..., 'config_file': ..., 'use_sim_time': False,
/// 'publish_rate': 10, 'warn_distance': 0.05, 'fixed_frame': 'base_link', 'tf_topic': 'tf'}]`,
/// byte for byte as PyYAML 6 dumps it (keys sorted, 2-space indent, block style).
pub(crate) const LAUNCH_DICT_FILE: &str = "/**:
  ros__parameters:
    config_file: /opt/ws/install/link_distance_monitor/share/link_distance_monitor/config/demo_pairs.yaml
    fixed_frame: base_link
    publish_rate: 10
    tf_topic: tf
    urdf_file: /opt/ws/install/link_distance_monitor/share/link_distance_monitor/robots/demo/demo_arm.urdf
    use_sim_time: false
    warn_distance: 0.05
";

#[test]
fn launch_node_with_name_namespace_files_dict_remap_and_arguments() {
    // Node(package='link_distance_monitor', executable='link_distance_monitor_node',
    //      name='link_distance_monitor', namespace='robot1',
    //      parameters=[params_file, {...}], remappings=[('/tf', '/robot1/tf')],
    //      arguments=['--log-level', 'debug'], ros_arguments=['--log-level', 'warn'])
    let params_file = repo_file("config/node_params.yaml");
    let dict_file = write_temp("launch_params_x1y2", LAUNCH_DICT_FILE);
    let dict_path = dict_file.display().to_string();
    let argv = [
        "node",
        "--log-level",
        "debug", // wrapper's subcommand + `arguments`
        "--ros-args",
        "--log-level",
        "warn", // `ros_arguments`
        "--ros-args",
        "-r",
        "__node:=link_distance_monitor",
        "-r",
        "__ns:=/robot1",
        "--params-file",
        &params_file,
        "--params-file",
        &dict_path,
        "-r",
        "/tf:=/robot1/tf",
    ];
    let a = args(&argv);
    // `arguments` are the program's own, untouched and in order (`--log-level` is only a ROS
    // flag inside --ros-args).
    assert_eq!(a.program_args, ["node", "--log-level", "debug"]);
    assert_eq!(a.default_log_level, Some(LogLevel::Warn));
    assert!(a.logger_levels.is_empty());
    assert_eq!(a.param_files, [PathBuf::from(&params_file), dict_file.clone()]);
    assert!(a.warnings.is_empty());

    let node = a.node_identity("link_distance_monitor", "/").unwrap();
    assert_eq!(
        node,
        NodeIdentity {
            name: "link_distance_monitor".into(),
            namespace: "/robot1".into(),
            fqn: "/robot1/link_distance_monitor".into()
        }
    );

    assert_eq!(a.remap_topic(&node, "/tf"), "/robot1/tf");
    assert_eq!(a.remap_topic(&node, "/tf_static"), "/tf_static");
    // The dict's relative `tf` resolves under the node's namespace.
    let o = a.parameter_overrides(&node.fqn).unwrap();
    let p = NodeParams::from_overrides(&o).unwrap();
    assert_eq!(a.resolve_topic(&node, &p.tf_topic).unwrap(), "/robot1/tf");
    assert_eq!(
        p.config_file,
        "/opt/ws/install/link_distance_monitor/share/link_distance_monitor/config/demo_pairs.yaml"
    );
    assert_eq!(
        p.urdf_file,
        "/opt/ws/install/link_distance_monitor/share/link_distance_monitor/robots/demo/demo_arm.urdf"
    );
    assert_eq!(p.fixed_frame, "base_link");
    // `publish_rate: 10` is an integer in YAML: accepted for the double parameter.
    assert_eq!(p.publish_rate, 10.0);
    assert_eq!(p.warn_distance, 0.05);
    assert!(!p.use_sim_time);
    // Values only in node_params.yaml keep its (default) values.
    assert_eq!(p.max_pose_age, 0.5);
    assert_eq!(p.eps, 1e-12);
    assert_eq!(p.max_descent_steps, 100_000);
    assert_eq!(
        p,
        NodeParams {
            config_file: p.config_file.clone(),
            urdf_file: p.urdf_file.clone(),
            fixed_frame: "base_link".into(),
            publish_rate: 10.0,
            warn_distance: 0.05,
            tf_topic: "tf".into(),
            ..NodeParams::default()
        }
    );
}

#[test]
fn shipped_node_params_yaml_sets_every_parameter_to_its_default() {
    let path = repo_file("config/node_params.yaml");
    let a = args(&["--ros-args", "--params-file", &path]);
    let o = a.parameter_overrides("/any/ns/some_node").unwrap();
    let mut names: Vec<&str> = o.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    let mut expected = NodeParams::list();
    expected.sort_unstable();
    assert_eq!(names, expected, "node_params.yaml must list every parameter");
    for (name, value) in &o {
        let d = NodeParams::descriptors().into_iter().find(|d| d.name == name).unwrap();
        assert_eq!(value, &d.default, "node_params.yaml value of {name} differs from the default");
    }
    assert_eq!(NodeParams::from_overrides(&o).unwrap(), NodeParams::default());
}

#[test]
fn launch_node_without_name_or_namespace_passes_only_ros_args_flag() {
    // Node(package=..., executable=...): cmd = [exe, '--ros-args'] and nothing else.
    let a = args(&["node", "--ros-args"]);
    assert_eq!(a.program_args, ["node"]);
    assert_eq!(root_node(&a).fqn, "/link_distance_monitor");
    assert!(a.remaps.is_empty());
    assert!(a.parameter_overrides("/link_distance_monitor").unwrap().is_empty());
}

#[test]
fn launch_parameter_description_becomes_p_rule() {
    // parameters=[Parameter('publish_rate', 5.0)] -> ['-p', 'publish_rate:=5.0'] (launch_ros
    // `_get_parameter_rule`), after a params file: the -p value wins because it comes later.
    let file = write_temp("p.yaml", "/**:\n  ros__parameters:\n    publish_rate: 1.0\n");
    let a = args(&[
        "node",
        "--ros-args",
        "-r",
        "__node:=m",
        "--params-file",
        &file.display().to_string(),
        "-p",
        "publish_rate:=5.0",
    ]);
    assert_eq!(overrides(&a, "/m")["publish_rate"], ParamValue::Double(5.0));
}

#[test]
fn ros2_run_with_params_and_remaps() {
    // ros2 run link_distance_monitor link_distance_monitor_node --ros-args -p ... -r ...
    let a = args(&[
        "node",
        "--ros-args",
        "-p",
        "use_joint_states:=true",
        "--param",
        "publish_rate:=20.0",
        "-p",
        "fixed_frame:=world",
        "--remap",
        "joint_states:=/arm/joint_states",
        "-r",
        "__node:=arm_monitor",
        "--log-level",
        "link_distance:=DEBUG",
        "--disable-rosout-logs",
        "--enable-stdout-logs",
        "--disable-external-lib-logs",
        "-e",
        "/arm",
        "--log-config-file",
        "/etc/log.conf",
    ]);
    assert_eq!(a.program_args, ["node"]);
    let node = a.node_identity("link_distance_monitor", "/").unwrap();
    assert_eq!(node.fqn, "/arm_monitor");
    let p = NodeParams::from_overrides(&a.parameter_overrides(&node.fqn).unwrap()).unwrap();
    assert!(p.use_joint_states);
    assert_eq!(p.publish_rate, 20.0);
    assert_eq!(p.fixed_frame, "world");
    // The relative rule `joint_states` expands to /joint_states in the root namespace.
    assert_eq!(a.resolve_topic(&node, &p.joint_states_topic).unwrap(), "/arm/joint_states");
    assert_eq!(a.logger_levels, [("link_distance".to_owned(), LogLevel::Debug)]);
    assert_eq!(a.default_log_level, None);
    assert_eq!(a.log_outputs.rosout, Some(false));
    assert_eq!(a.log_outputs.stdout, Some(true));
    assert_eq!(a.log_outputs.external_lib, Some(false));
    assert_eq!(a.enclave.as_deref(), Some("/arm"));
    assert_eq!(a.log_config_file, Some(PathBuf::from("/etc/log.conf")));
}
