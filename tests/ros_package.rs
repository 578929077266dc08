//! The ROS 2 package around the crate, checked with tools we did not write, as far as a machine
//! without ROS allows:
//! - `package.xml` parsed and validated by `catkin_pkg` (the parser colcon, rosdep and bloom use),
//!   and compared with Cargo.toml and with the packages our `.msg`/`.srv` files refer to;
//! - `CMakeLists.txt` configured, built and installed by real CMake against stand-ins for the
//!   ament/rosidl CMake packages (which only exist in a ROS installation) and a stand-in `cargo`
//!   that records how it was called and puts the already built `link_distance` where cargo would.
//!   The installed layout must be what `ros2 run` and `ros2 launch` look for, and the installed
//!   node wrapper must start the binary.
//!
//! What stays unchecked here: rosidl's own generation of C++/Python code (it needs a ROS
//! installation: see docs/ros_workspace.md).

use std::collections::BTreeSet;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch folder (removed first).
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ldm_ros_package_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `LDM_PYTHON`, else the repository's `.venv` (scripts/setup-python.sh installs catkin_pkg).
fn python() -> PathBuf {
    std::env::var_os("LDM_PYTHON").map(PathBuf::from).unwrap_or_else(|| repo().join(".venv/bin/python"))
}

/// The packages our interface files refer to (`pkg/Type` field types).
fn interface_dependencies() -> BTreeSet<String> {
    let mut deps = BTreeSet::new();
    for dir in ["msg", "srv"] {
        for e in std::fs::read_dir(repo().join(dir)).unwrap() {
            let text = std::fs::read_to_string(e.unwrap().path()).unwrap();
            for line in text.lines() {
                let line = line.split('#').next().unwrap().trim();
                if let Some(ty) = line.split_whitespace().next() {
                    if let Some((pkg, _)) = ty.split_once('/') {
                        deps.insert(pkg.to_string());
                    }
                }
            }
        }
    }
    deps
}

fn interface_files() -> BTreeSet<String> {
    let mut files = BTreeSet::new();
    for dir in ["msg", "srv"] {
        for e in std::fs::read_dir(repo().join(dir)).unwrap() {
            files.insert(format!("{dir}/{}", e.unwrap().file_name().to_string_lossy()));
        }
    }
    files
}

#[test]
fn package_xml_is_a_valid_ros_manifest_that_matches_the_crate() {
    let code = r#"
import json, sys
from catkin_pkg.package import parse_package
warnings = []
pkg = parse_package(sys.argv[1], warnings=warnings)
pkg.validate(warnings=warnings)
print(json.dumps({
    "name": pkg.name, "version": pkg.version, "format": pkg.package_format,
    "build_type": pkg.get_build_type(),
    "buildtool": [d.name for d in pkg.buildtool_depends],
    "build": [d.name for d in pkg.build_depends],
    "exec": [d.name for d in pkg.exec_depends],
    "groups": [g.name for g in pkg.member_of_groups],
    "warnings": warnings,
}))
"#;
    let out = Command::new(python()).arg("-c").arg(code).arg(repo().join("package.xml")).output().unwrap_or_else(|e| {
        panic!("cannot run {}: {e}; run `bash scripts/setup-python.sh` (it installs catkin_pkg)", python().display())
    });
    assert!(
        out.status.success(),
        "catkin_pkg refused package.xml (or is missing: run `bash scripts/setup-python.sh`):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: Value = serde_json::from_slice(&out.stdout).expect("JSON from the catkin_pkg script");
    let names = |k: &str| -> BTreeSet<String> {
        m[k].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect()
    };
    assert_eq!(m["warnings"], serde_json::json!([]), "catkin_pkg warnings");
    assert_eq!(m["name"], env!("CARGO_PKG_NAME"), "package name = crate name (launch files and `ros2 run` use it)");
    assert_eq!(m["version"], env!("CARGO_PKG_VERSION"), "package.xml and Cargo.toml versions");
    assert_eq!(m["format"], 3);
    assert_eq!(m["build_type"], "ament_cmake");
    assert!(
        names("groups").contains("rosidl_interface_packages"),
        "an interface package must be in rosidl_interface_packages"
    );
    for t in ["ament_cmake", "rosidl_default_generators"] {
        assert!(names("buildtool").contains(t), "buildtool_depend {t}");
    }
    assert!(names("exec").contains("rosidl_default_runtime"), "exec_depend rosidl_default_runtime");
    let deps = interface_dependencies();
    assert!(
        deps.contains("std_msgs") && deps.contains("geometry_msgs"),
        "interface dependencies read from msg/ and srv/: {deps:?}"
    );
    for d in &deps {
        assert!(
            names("build").contains(d) && names("exec").contains(d),
            "msg/srv files use {d}: package.xml must <depend> on it"
        );
    }
}

/// A stand-in CMake package `name` whose config file holds `body`.
fn stub_package(prefix: &Path, name: &str, body: &str) {
    let dir = prefix.join("share").join(name).join("cmake");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{name}Config.cmake")), body).unwrap();
}

fn run(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e} (is cmake installed? scripts/test.sh installs it)"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{what} failed ({}):\n{text}", out.status);
    text
}

#[test]
fn cmake_builds_and_installs_the_node_where_ros2_run_finds_it() {
    let dir = scratch("cmake");
    let (prefix, build, install) = (dir.join("stubs"), dir.join("build"), dir.join("install"));
    let calls = dir.join("rosidl_calls.txt");
    // ament_cmake: ament_package() and ament_export_dependencies() record nothing we need.
    stub_package(
        &prefix,
        "ament_cmake",
        "macro(ament_package)\nendmacro()\nmacro(ament_export_dependencies)\nendmacro()\n",
    );
    // rosidl: record the interface files and dependencies, and check the files exist.
    stub_package(
        &prefix,
        "rosidl_default_generators",
        &format!(
            "function(rosidl_generate_interfaces target)\n\
             cmake_parse_arguments(R \"\" \"\" \"DEPENDENCIES\" ${{ARGN}})\n\
             foreach(f ${{R_UNPARSED_ARGUMENTS}})\n\
               if(NOT EXISTS \"${{CMAKE_CURRENT_SOURCE_DIR}}/${{f}}\")\n\
                 message(FATAL_ERROR \"rosidl_generate_interfaces: no file ${{f}}\")\n\
               endif()\n\
               file(APPEND \"{calls}\" \"file ${{f}}\\n\")\n\
             endforeach()\n\
             foreach(d ${{R_DEPENDENCIES}})\n\
               if(NOT ${{d}}_FOUND)\n\
                 message(FATAL_ERROR \"rosidl_generate_interfaces: dependency ${{d}} was not found first\")\n\
               endif()\n\
               file(APPEND \"{calls}\" \"dependency ${{d}}\\n\")\n\
             endforeach()\n\
             endfunction()\n",
            calls = calls.display()
        ),
    );
    for p in ["std_msgs", "geometry_msgs"] {
        stub_package(&prefix, p, "");
    }
    // cargo: record the call, and put the binary this test suite built where cargo would.
    let cargo_log = dir.join("cargo_calls.txt");
    let fake_cargo = dir.join("cargo");
    std::fs::write(
        &fake_cargo,
        format!(
            "#!/bin/sh\nprintf 'CARGO_TARGET_DIR=%s args=%s\\n' \"$CARGO_TARGET_DIR\" \"$*\" >> '{log}'\n\
             mkdir -p \"$CARGO_TARGET_DIR/release\" && cp '{bin}' \"$CARGO_TARGET_DIR/release/link_distance\"\n",
            log = cargo_log.display(),
            bin = env!("CARGO_BIN_EXE_link_distance")
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake_cargo, std::fs::Permissions::from_mode(0o755)).unwrap();

    run(
        Command::new("cmake")
            .arg("-S")
            .arg(repo())
            .arg("-B")
            .arg(&build)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display()))
            .arg(format!("-DCARGO_EXECUTABLE={}", fake_cargo.display()))
            .arg(format!("-DCMAKE_INSTALL_PREFIX={}", install.display()))
            .arg("-DBUILD_TESTING=OFF"),
        "cmake configure",
    );
    run(Command::new("cmake").arg("--build").arg(&build), "cmake --build");
    run(Command::new("cmake").arg("--install").arg(&build), "cmake --install");

    // rosidl got every interface file and the dependencies they use.
    let rosidl = std::fs::read_to_string(&calls).expect("rosidl_generate_interfaces was called");
    let files: BTreeSet<String> = rosidl.lines().filter_map(|l| l.strip_prefix("file ")).map(String::from).collect();
    assert_eq!(files, interface_files(), "CMakeLists.txt must generate every file in msg/ and srv/");
    let deps: BTreeSet<String> =
        rosidl.lines().filter_map(|l| l.strip_prefix("dependency ")).map(String::from).collect();
    assert_eq!(deps, interface_dependencies(), "rosidl DEPENDENCIES = the packages the interface files use");

    // cargo was asked for the release binary of this manifest, its output kept in the build folder.
    let cargo = std::fs::read_to_string(&cargo_log).expect("the cargo stand-in was called");
    let line = cargo.lines().next().unwrap();
    assert!(line.contains(&format!("CARGO_TARGET_DIR={}", build.join("cargo").display())), "{line}");
    for a in [
        "build",
        "--release",
        "--locked",
        "--bin link_distance",
        &format!("--manifest-path {}/Cargo.toml", repo().display()),
    ] {
        assert!(line.contains(a), "cargo called without {a}: {line}");
    }

    // The layout `ros2 run link_distance_monitor <exe>` and `ros2 launch link_distance_monitor
    // link_distance_monitor.launch.py` look for.
    let lib = install.join("lib/link_distance_monitor");
    for exe in ["link_distance", "link_distance_monitor_node"] {
        let p = lib.join(exe);
        let mode = std::fs::metadata(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())).permissions().mode();
        assert!(mode & 0o111 != 0, "{} is not executable", p.display());
    }
    let share = install.join("share/link_distance_monitor");
    for f in [
        "launch/link_distance_monitor.launch.py",
        "config/node_params.yaml",
        "config/demo_pairs.yaml",
        "robots/demo/demo_arm.urdf",
    ] {
        assert!(share.join(f).is_file(), "not installed: share/link_distance_monitor/{f}");
    }
    // The demo pairs file finds its robot relative to itself in share/ too.
    let cfg = share.join("config/demo_pairs.yaml");
    let check = Command::new(lib.join("link_distance")).args(["hull", "--config"]).arg(&cfg).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&check.stdout), String::from_utf8_lossy(&check.stderr));
    assert!(check.status.success(), "the installed binary on the installed demo config:\n{text}");

    // The node wrapper starts the binary's node subcommand with the arguments passed on.
    let help =
        run(Command::new(lib.join("link_distance_monitor_node")).arg("--help"), "link_distance_monitor_node --help");
    assert!(help.contains("--ros-args"), "the wrapper did not reach `link_distance node`:\n{help}");
    let _ = std::fs::remove_dir_all(&dir);
}
