//! YAML value typing and parameter files, as rcl reads them.

use super::*;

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
