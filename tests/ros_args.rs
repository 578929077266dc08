//! The ROS 2 command line, parameters files and the node's parameter model.
//!
//! Command lines are the ones launch_ros (Jazzy) builds, from `launch_ros/actions/node.py`:
//! - `Node.__init__`: `cmd = [executable] + arguments`, then `['--ros-args'] + ros_arguments`
//!   when given, then `'--ros-args'` and `['-r', '__node:=<name>']` when `name` is given;
//! - `Node._perform_substitutions`: `['-r', '__ns:=<ns>']` (namespace made absolute), then per
//!   `parameters` element `['--params-file', path]` (a dict is first written by
//!   `_create_params_file_from_dict` as `yaml.dump({'/**': {'ros__parameters': params}},
//!   default_flow_style=False)`) or `['-p', 'name:=value']`, then `['-r', 'src:=dst']` per
//!   remapping.
//!
//! Our installed `link_distance_monitor_node` wrapper runs `link_distance node "$@"`, so the
//! binary's arguments (after the program name) start with `node`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use link_distance_monitor::ros::args::{
    DiscoveryRange, EnvError, LogLevel, NodeIdentity, RemapKind, RmwImplementation, RosArgs, RosArgsError, RosEnv,
    ServiceMappingKind,
};
use link_distance_monitor::ros::params::{NodeParams, ParamError, ParamType, ParamValue};
use proptest::prelude::*;

fn write_temp(name: &str, text: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!("ros_args_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}_{name}", N.fetch_add(1, Ordering::SeqCst)));
    std::fs::write(&path, text).unwrap();
    path
}

fn repo_file(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel).display().to_string()
}

fn args(v: &[&str]) -> RosArgs {
    RosArgs::parse(v).unwrap_or_else(|e| panic!("{v:?} should parse: {e}"))
}

fn parse_err(v: &[&str]) -> RosArgsError {
    match RosArgs::parse(v) {
        Ok(a) => panic!("{v:?} should fail, parsed {a:?}"),
        Err(e) => e,
    }
}

fn overrides(a: &RosArgs, fqn: &str) -> HashMap<String, ParamValue> {
    a.parameter_overrides(fqn).unwrap().into_iter().collect()
}

fn one_param(value: &str) -> ParamValue {
    let a = args(&["--ros-args", "-p", &format!("x:={value}")]);
    let o = overrides(&a, "/n");
    o["x"].clone()
}

fn root_node(a: &RosArgs) -> NodeIdentity {
    a.node_identity("link_distance_monitor", "/").unwrap()
}

// ---------------------------------------------------------------- launch_ros command lines

/// The file `_create_params_file_from_dict` writes for
/// `parameters=[{'urdf_file': ..., 'config_file': ..., 'use_sim_time': False,
/// 'publish_rate': 10, 'warn_distance': 0.05, 'fixed_frame': 'base_link', 'tf_topic': 'tf'}]`,
/// byte for byte as PyYAML 6 dumps it (keys sorted, 2-space indent, block style).
const LAUNCH_DICT_FILE: &str = "/**:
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

// ---------------------------------------------------------------- sections and program args

#[test]
fn several_sections_and_double_dash_keep_program_args_in_order() {
    let a = args(&[
        "a",
        "--ros-args",
        "-p",
        "x:=1",
        "--",
        "b",
        "--ros-args",
        "--ros-args",
        "-r",
        "f:=g",
        "--",
        "-p",
        "c=d",
        "--",
    ]);
    assert_eq!(a.program_args, ["a", "b", "-p", "c=d", "--"]);
    assert_eq!(a.remaps.len(), 1);
    assert_eq!(overrides(&a, "/n").len(), 1, "only x, not the program's -p");
    // rcl quirk: outside --ros-args, `c:=d` is a (deprecated) remap rule, not a program arg.
    let b = args(&["-p", "c:=d"]);
    assert_eq!(b.program_args, ["-p"]);
    assert_eq!(b.remaps.len(), 1);
    assert_eq!(b.warnings.len(), 1);
}

#[test]
fn bare_remap_outside_ros_args_is_deprecated_but_applied() {
    let a = args(&["--flag", "__ns:=/old", "/a:=/b", "plain"]);
    assert_eq!(a.program_args, ["--flag", "plain"]);
    assert_eq!(a.warnings.len(), 2);
    assert!(a.warnings[0].contains("deprecated") && a.warnings[0].contains("__ns:=/old"));
    let node = a.node_identity("n", "/").unwrap();
    assert_eq!(node.namespace, "/old");
    assert_eq!(a.remap_topic(&node, "/a"), "/b");
    // Not a valid rule: stays the program's.
    let b = args(&["x:=", "1:=2"]);
    assert_eq!(b.program_args, ["x:=", "1:=2"]);
}

// ---------------------------------------------------------------- remapping

#[test]
fn remap_matching_follows_rcl() {
    let a = args(&[
        "--ros-args",
        "-r",
        "other_node:/tf:=/nope",
        "-r",
        "tf:=robot/tf",
        "-r",
        "/tf:=/second",
        "-r",
        "~/distances:=/shared/distances",
        "-r",
        "rosservice://~/query_distances:=/svc",
        "-r",
        "rostopic:///clock:=/sim/clock",
        "-r",
        "__ns:=/r1",
    ]);
    let node = a.node_identity("mon", "/").unwrap();
    assert_eq!(node.fqn, "/r1/mon");
    // `tf` expands to /r1/tf (not /tf): the absolute rule applies to /tf.
    assert_eq!(a.remap_topic(&node, "/r1/tf"), "/r1/robot/tf");
    assert_eq!(a.remap_topic(&node, "/tf"), "/second");
    assert_eq!(a.remap_topic(&node, "/r1/mon/distances"), "/shared/distances");
    assert_eq!(a.resolve_topic(&node, "~/distances").unwrap(), "/shared/distances");
    // Service-only and topic-only rules.
    assert_eq!(a.remap_topic(&node, "/r1/mon/query_distances"), "/r1/mon/query_distances");
    assert_eq!(a.remap_service(&node, "/r1/mon/query_distances"), "/svc");
    assert_eq!(a.remap_topic(&node, "/clock"), "/sim/clock");
    assert_eq!(a.remap_service(&node, "/clock"), "/clock");
    // A node-targeted rule applies to that node only.
    let other = a.node_identity("other_node", "/").unwrap();
    assert_eq!(a.remap_topic(&other, "/tf"), "/nope");
}

#[test]
fn node_name_and_namespace_rules() {
    let a = args(&[
        "--ros-args",
        "-r",
        "mon:__node:=renamed",
        "-r",
        "__name:=never",
        "-r",
        "renamed:__ns:=/for_renamed",
        "-r",
        "mon:__ns:=/for_old",
    ]);
    // Name rule looked up with the original name; the first match wins.
    let n = a.node_identity("mon", "/").unwrap();
    assert_eq!(n.name, "renamed");
    // Namespace rule looked up with the remapped name (rcl node.c).
    assert_eq!(n.namespace, "/for_renamed");
    let m = a.node_identity("x", "/ns").unwrap();
    assert_eq!((m.name.as_str(), m.namespace.as_str()), ("never", "/ns"));
    assert_eq!(args(&["--ros-args", "-r", "__ns:=/"]).node_identity("a", "/x").unwrap().fqn, "/a");
    let rule = &args(&["--ros-args", "-r", "a:b/c:=d"]).remaps[0];
    assert_eq!(rule.node.as_deref(), Some("a"));
    assert_eq!(rule.kind, RemapKind::Name { topics: true, services: true, from: "b/c".into() });
}

// ---------------------------------------------------------------- YAML typing

#[test]
fn yaml_value_typing_matches_rcl() {
    use ParamValue::*;
    let table: &[(&str, ParamValue)] = &[
        ("1", Integer(1)),
        ("-7", Integer(-7)),
        ("+3", Integer(3)),
        ("0x1F", Integer(31)),
        ("010", Integer(8)), // strtoll base 0: octal
        ("08", Double(8.0)), // not octal, but a whole-string strtod
        ("9223372036854775807", Integer(i64::MAX)),
        ("9223372036854775808", Double(2f64.powi(63))), // ERANGE for strtoll
        ("1.0", Double(1.0)),
        ("1.", Double(1.0)),
        (".5", Double(0.5)),
        ("1e3", Double(1000.0)),
        ("-2.5E-2", Double(-0.025)),
        ("0x1p3", Double(8.0)),
        ("0x1e", Integer(30)),
        ("0x1.8p1", Double(3.0)),
        ("1e-400", String("1e-400".into())), // underflow: ERANGE for strtod
        ("inf", Double(f64::INFINITY)),
        ("-.inf", Double(f64::NEG_INFINITY)),
        ("true", Bool(true)),
        ("False", Bool(false)),
        ("yes", Bool(true)),
        ("On", Bool(true)),
        ("n", Bool(false)),
        ("\"yes\"", String("yes".into())),
        ("'1'", String("1".into())),
        ("!!str 1", String("1".into())),
        ("null", String("null".into())),
        ("~", String("~".into())),
        ("1_000", String("1_000".into())),
        ("1e", String("1e".into())),
        ("1e999", String("1e999".into())), // ERANGE for strtod
        ("hello world", String("hello world".into())),
        ("''", String(std::string::String::new())),
        ("[1, 2]", IntegerArray(vec![1, 2])),
        ("[1.0, 2.5]", DoubleArray(vec![1.0, 2.5])),
        ("[true, off]", BoolArray(vec![true, false])),
        ("[a, 'b', \"1\"]", StringArray(vec!["a".into(), "b".into(), "1".into()])),
    ];
    for (text, expected) in table {
        assert_eq!(&one_param(text), expected, "typing of {text}");
    }
    let ParamValue::Double(nan) = one_param(".nan") else { panic!(".nan is a double") };
    assert!(nan.is_nan());
    let ParamValue::Double(nan) = one_param("nan") else { panic!("nan is a double (strtod)") };
    assert!(nan.is_nan());
}

#[test]
fn yaml_values_rcl_rejects() {
    for (value, needle) in [
        ("[1, 2.0]", "one type"),
        ("{a: 1}", "mapping"),
        ("", "no value"),
        ("[[1]]", "inside a sequence"),
        ("*a", "aliases"),
        ("[1", "invalid YAML"),
    ] {
        let e = parse_err(&["--ros-args", "-p", &format!("x:={value}")]);
        let msg = e.to_string();
        assert!(matches!(e, RosArgsError::InvalidParam { position: 2, .. }), "{value}: {e:?}");
        assert!(
            msg.contains(needle) && msg.contains("-p"),
            "{value}: message '{msg}' should name the problem '{needle}' and the flag"
        );
    }
}

// ---------------------------------------------------------------- params files

#[test]
fn params_file_node_keys_wildcards_and_nesting() {
    let file = write_temp(
        "nodes.yaml",
        "\
/**:
  ros__parameters:
    all: 1
/*:
  ros__parameters:
    root_only: 1
mon:
  ros__parameters:
    by_name: 1
/r1/mon:
  ros__parameters:
    by_fqn: 1
r1:
  mon:
    ros__parameters:
      nested_ns: 1
      group:
        sub:
          leaf: 2
/r1/*:
  ros__parameters:
    any_in_r1: 1
/**/mon:
  ros__parameters:
    mon_anywhere: 1
/other:
  ros__parameters:
    never: 1
",
    );
    let a = args(&["--ros-args", "--params-file", &file.display().to_string()]);
    let names = |fqn: &str| {
        let mut v: Vec<String> = a.parameter_overrides(fqn).unwrap().into_iter().map(|(n, _)| n).collect();
        v.sort();
        v
    };
    assert_eq!(names("/r1/mon"), ["all", "any_in_r1", "by_fqn", "group.sub.leaf", "mon_anywhere", "nested_ns"]);
    // rclcpp prepends '/' to `mon`, so it only matches at the root namespace.
    assert_eq!(names("/mon"), ["all", "by_name", "mon_anywhere", "root_only"]);
    assert_eq!(names("/a/b/mon"), ["all", "mon_anywhere"]);
    assert_eq!(names("/r1/other"), ["all", "any_in_r1"]);
    assert_eq!(overrides(&a, "/r1/mon")["group.sub.leaf"], ParamValue::Integer(2));
    assert_eq!(a.parameter_entries().len(), 8);
}

#[test]
fn precedence_is_rcl_entry_order_not_file_order() {
    let f1 =
        write_temp("f1.yaml", "/**:\n  ros__parameters:\n    a: 1\n    b: 1\n/mon:\n  ros__parameters:\n    a: 2\n");
    let f2 = write_temp("f2.yaml", "/**:\n  ros__parameters:\n    a: 3\n    b: 3\n");
    let (f1, f2) = (f1.display().to_string(), f2.display().to_string());
    // b: the later file wins. a: `/mon` was first seen after `/**`, so it wins over the later
    // `/**` value (rclcpp applies entries in first-seen order).
    let a = args(&["--ros-args", "--params-file", &f1, "--params-file", &f2]);
    let o = overrides(&a, "/mon");
    assert_eq!((o["a"].clone(), o["b"].clone()), (ParamValue::Integer(2), ParamValue::Integer(3)));
    // -p goes into the same store in command-line order: after the file it wins...
    let a = args(&["--ros-args", "--params-file", &f2, "-p", "b:=4"]);
    assert_eq!(overrides(&a, "/mon")["b"], ParamValue::Integer(4));
    // ...before the file, the file wins.
    let a = args(&["--ros-args", "-p", "b:=4", "--params-file", &f2]);
    assert_eq!(overrides(&a, "/mon")["b"], ParamValue::Integer(3));
    // A node-prefixed -p applies to that (root-namespace) node only.
    let a = args(&["--ros-args", "-p", "mon:b:=5", "-p", "other:b:=6"]);
    assert_eq!(overrides(&a, "/mon")["b"], ParamValue::Integer(5));
    assert!(!overrides(&a, "/ns/mon").contains_key("b"));
}

#[test]
fn params_file_errors_name_file_and_line() {
    let cases: &[(&str, &str, usize)] = &[
        ("/**:\n  ros__parameters:\n    a: [1, 2.0]\n", "one type", 3),
        ("/**:\n  a: 1\n", "ros__parameters", 2),
        ("ros__parameters:\n  a: 1\n", "no node name", 1),
        ("/**:\n  ros__parameters:\n    a:\n", "no value", 3),
        ("/**:\n  ros__parameters: 3\n", "must be a mapping", 2),
        ("/**:\n  ros__parameters:\n    a: &x 1\n    b: *x\n", "aliases", 4),
        ("/**:\n  ros__parameters:\n    a: [1\n", "YAML", 0),
        ("/bad name/n:\n  ros__parameters:\n    a: 1\n", "bad name", 2),
        ("- 1\n", "mapping of node names", 1),
    ];
    for (text, needle, line) in cases {
        let path = write_temp("bad.yaml", text);
        let e = parse_err(&["x", "--ros-args", "--params-file", &path.display().to_string()]);
        let msg = e.to_string();
        let RosArgsError::ParamsFileInvalid { path: p, position, line: l, .. } = &e else { panic!("{text:?}: {e:?}") };
        assert_eq!((p, *position), (&path, 3), "{text:?}");
        if *line > 0 {
            assert_eq!(*l, *line, "{text:?}: {msg}");
        } else {
            assert!(*l >= 3, "syntax error line for {text:?}: {msg}");
        }
        assert!(
            msg.contains(&path.display().to_string()) && msg.contains(needle),
            "{text:?}: '{msg}' should contain '{needle}'"
        );
    }
}

#[test]
fn empty_sequence_fails_only_for_nodes_it_applies_to() {
    let path =
        write_temp("empty.yaml", "/other:\n  ros__parameters:\n    list: []\n/mon:\n  ros__parameters:\n    a: 1\n");
    let a = args(&["--ros-args", "--params-file", &path.display().to_string()]);
    assert_eq!(overrides(&a, "/mon")["a"], ParamValue::Integer(1));
    let e = a.parameter_overrides("/other").unwrap_err();
    assert!(matches!(e, RosArgsError::NodeParameter { .. }));
    assert!(e.to_string().contains("list") && e.to_string().contains("empty"), "{e}");
}

#[test]
fn comment_only_and_multi_document_files() {
    let path = write_temp("c.yaml", "# nothing here\n");
    assert!(args(&["--ros-args", "--params-file", &path.display().to_string()])
        .parameter_overrides("/n")
        .unwrap()
        .is_empty());
    let path = write_temp("m.yaml", "/**:\n  ros__parameters:\n    a: 1\n---\n/**:\n  ros__parameters:\n    a: 2\n");
    assert_eq!(
        overrides(&args(&["--ros-args", "--params-file", &path.display().to_string()]), "/n")["a"],
        ParamValue::Integer(2)
    );
}

// ---------------------------------------------------------------- command-line errors

#[test]
fn every_command_line_error_names_argument_and_position() {
    type Case<'a> = (Vec<&'a str>, fn(&RosArgsError) -> bool, Vec<&'a str>);
    let cases: Vec<Case> = vec![
        (
            vec!["--ros-args", "-r"],
            |e| matches!(e, RosArgsError::MissingValue { position: 1, .. }),
            vec!["'-r'", "argument 1", "remap rule"],
        ),
        (
            vec!["--ros-args", "--params-file"],
            |e| matches!(e, RosArgsError::MissingValue { .. }),
            vec!["--params-file"],
        ),
        (vec!["--ros-args", "-e"], |e| matches!(e, RosArgsError::MissingValue { .. }), vec!["'-e'", "enclave"]),
        (vec!["--ros-args", "--log-level"], |e| matches!(e, RosArgsError::MissingValue { .. }), vec!["--log-level"]),
        (
            vec!["--ros-args", "-r", "foo"],
            |e| matches!(e, RosArgsError::InvalidRemap { position: 2, .. }),
            vec!["-r foo", "':='"],
        ),
        (vec!["--ros-args", "-r", "a:=b c"], |e| matches!(e, RosArgsError::InvalidRemap { .. }), vec!["a:=b c"]),
        (vec!["--ros-args", "-r", "/a/*:=b"], |e| matches!(e, RosArgsError::InvalidRemap { .. }), vec!["wildcards"]),
        (
            vec!["--ros-args", "-r", "__ns:=relative"],
            |e| matches!(e, RosArgsError::InvalidRemap { .. }),
            vec!["fully qualified namespace"],
        ),
        (
            vec!["--ros-args", "-r", "__node:=1abc"],
            |e| matches!(e, RosArgsError::InvalidRemap { .. }),
            vec!["node name"],
        ),
        (
            vec!["--ros-args", "-p", "foo"],
            |e| matches!(e, RosArgsError::InvalidParam { position: 2, .. }),
            vec!["-p foo", "':='"],
        ),
        (vec!["--ros-args", "-p", "a..b:=1"], |e| matches!(e, RosArgsError::InvalidParam { .. }), vec!["a..b:=1"]),
        (
            vec!["--ros-args", "--log-level", "loud"],
            |e| matches!(e, RosArgsError::InvalidLogLevel { position: 2, .. }),
            vec!["loud"],
        ),
        (
            vec!["--ros-args", "--log-level", ":=info"],
            |e| matches!(e, RosArgsError::InvalidLogLevel { .. }),
            vec![":=info"],
        ),
        (
            vec!["x", "--ros-args", "--bogus"],
            |e| matches!(e, RosArgsError::UnknownRosArg { position: 2, .. }),
            vec!["--bogus", "argument 2", "'--'"],
        ),
        (
            vec!["--ros-args", "-p", "x:=1", "stray"],
            |e| matches!(e, RosArgsError::UnknownRosArg { position: 3, .. }),
            vec!["stray"],
        ),
        (
            vec!["--ros-args", "--params-file", "/nonexistent/dir/p.yaml"],
            |e| matches!(e, RosArgsError::ParamsFileUnreadable { position: 2, .. }),
            vec!["/nonexistent/dir/p.yaml", "cannot be read"],
        ),
    ];
    for (argv, is_variant, needles) in cases {
        let e = parse_err(&argv);
        assert!(is_variant(&e), "{argv:?}: {e:?}");
        let msg = e.to_string();
        for n in needles {
            assert!(msg.contains(n), "{argv:?}: '{msg}' should contain '{n}'");
        }
    }
}

#[test]
fn log_levels_are_case_insensitive_and_last_wins() {
    let a = args(&[
        "--ros-args",
        "--log-level",
        "INFO",
        "--log-level",
        "Error",
        "--log-level",
        "rcl:=warn",
        "--log-level",
        "rcl:=fatal",
        "--log-level",
        "my.logger:=debug",
    ]);
    assert_eq!(a.default_log_level, Some(LogLevel::Error));
    assert_eq!(a.logger_levels, [("rcl".to_owned(), LogLevel::Fatal), ("my.logger".to_owned(), LogLevel::Debug)]);
}

#[cfg(unix)]
#[test]
fn non_utf8_argument_is_an_error() {
    use std::os::unix::ffi::OsStringExt;
    let argv = vec!["--ros-args".into(), std::ffi::OsString::from_vec(vec![b'-', b'p', 0xff])];
    let e = RosArgs::parse_os(argv).unwrap_err();
    assert!(matches!(e, RosArgsError::NotUtf8 { position: 1, .. }), "{e:?}");
}

#[test]
fn invalid_names_are_errors_not_panics() {
    let a = args(&[]);
    let e = a.node_identity("1bad", "/").unwrap_err();
    assert!(e.to_string().contains("1bad"), "{e}");
    let e = a.node_identity("ok", "no_slash").unwrap_err();
    assert!(e.to_string().contains("no_slash"), "{e}");
    let node = a.node_identity("ok", "/").unwrap();
    for bad in ["a b", "/a//b", "/a/", "~x", "{unknown}/t", ""] {
        assert!(matches!(a.resolve_topic(&node, bad), Err(RosArgsError::InvalidName(_))), "{bad}");
    }
    assert_eq!(a.resolve_topic(&node, "{node}/x").unwrap(), "/ok/x");
}

// ---------------------------------------------------------------- environment

fn env(pairs: &[(&str, &str)]) -> Result<RosEnv, EnvError> {
    RosEnv::from_map(&pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect())
}

#[test]
fn environment_defaults_and_values() {
    let e = env(&[]).unwrap();
    assert_eq!(
        (e.domain_id, e.discovery_range, e.rmw, e.service_mapping),
        (0, DiscoveryRange::Subnet, RmwImplementation::FastDds, ServiceMappingKind::Enhanced)
    );
    assert!(e.notes.is_empty() && e.static_peers.is_empty());
    let e = env(&[
        ("ROS_DOMAIN_ID", "232"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ("ROS_STATIC_PEERS", "10.0.0.2; robot.local;"),
        ("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp"),
    ])
    .unwrap();
    assert_eq!((e.domain_id, e.discovery_range), (232, DiscoveryRange::Localhost));
    assert_eq!(e.static_peers, ["10.0.0.2", "robot.local"]);
    assert_eq!((e.rmw, e.service_mapping), (RmwImplementation::CycloneDds, ServiceMappingKind::Cyclone));
    assert_eq!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap().discovery_range, DiscoveryRange::Off);
    assert_eq!(
        env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT")]).unwrap().discovery_range,
        DiscoveryRange::SystemDefault
    );
    assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0, "empty counts as unset");
    let c = env(&[("RMW_IMPLEMENTATION", "rmw_connextdds"), ("RMW_CONNEXT_REQUEST_REPLY_MAPPING", "basic")]).unwrap();
    assert_eq!(c.service_mapping, ServiceMappingKind::Basic);
    assert_eq!(env(&[("RMW_IMPLEMENTATION", "rmw_connextdds")]).unwrap().service_mapping, ServiceMappingKind::Enhanced);
}

#[test]
fn legacy_localhost_only_wins_with_notes() {
    let e = env(&[("ROS_LOCALHOST_ONLY", "1"), ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"), ("ROS_STATIC_PEERS", "a")])
        .unwrap();
    assert_eq!(e.discovery_range, DiscoveryRange::Localhost);
    assert!(e.static_peers.is_empty());
    assert_eq!(e.notes.len(), 2);
    assert!(e.notes[0].contains("deprecated"));
    assert!(env(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().notes.is_empty());
}

#[test]
fn environment_errors_name_variable_and_value() {
    for (pairs, needle) in [
        (vec![("ROS_DOMAIN_ID", "233")], "ROS_DOMAIN_ID='233'"),
        (vec![("ROS_DOMAIN_ID", "-1")], "ROS_DOMAIN_ID='-1'"),
        (vec![("ROS_DOMAIN_ID", "7 ")], "ROS_DOMAIN_ID='7 '"),
        (vec![("ROS_DOMAIN_ID", "abc")], "0..=232"),
        (vec![("ROS_AUTOMATIC_DISCOVERY_RANGE", "subnet")], "ROS_AUTOMATIC_DISCOVERY_RANGE='subnet'"),
        (vec![("ROS_LOCALHOST_ONLY", "yes")], "ROS_LOCALHOST_ONLY='yes'"),
        (vec![("RMW_IMPLEMENTATION", "rmw_zenoh_cpp")], "rmw_zenoh_cpp"),
        (
            vec![("RMW_IMPLEMENTATION", "rmw_connextdds"), ("RMW_CONNEXT_REQUEST_REPLY_MAPPING", "x")],
            "RMW_CONNEXT_REQUEST_REPLY_MAPPING='x'",
        ),
    ] {
        let e = env(&pairs).unwrap_err();
        assert!(e.to_string().contains(needle), "{pairs:?}: {e}");
    }
}

// ---------------------------------------------------------------- NodeParams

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
    assert_eq!(names.len(), 21);
    let defaults = NodeParams::default();
    for desc in &d {
        assert!(!desc.description.is_empty(), "{}", desc.name);
        assert_eq!(desc.default.param_type(), desc.param_type, "{}", desc.name);
        assert_eq!(defaults.get(desc.name), Some(desc.default.clone()));
    }
    let ro: Vec<&str> = d.iter().filter(|d| d.read_only).map(|d| d.name).collect();
    assert!(ro.contains(&"urdf_file") && ro.contains(&"tf_topic") && !ro.contains(&"publish_rate"), "{ro:?}");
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

fn arg_strategy() -> impl Strategy<Value = String> {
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
