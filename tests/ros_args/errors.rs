//! Command-line errors and the ROS environment variables.

use super::*;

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

pub(crate) fn env(pairs: &[(&str, &str)]) -> Result<RosEnv, EnvError> {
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
