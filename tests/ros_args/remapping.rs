//! Sections, program arguments and remapping rules, as rcl reads them.

use super::*;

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
