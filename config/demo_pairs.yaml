# Monitored pairs of the demo arm (robots/demo/demo_arm.urdf).
#   cargo run --release -- hull --config config/demo_pairs.yaml
# Every relative path in this file is relative to this file's folder. Unknown keys are errors.

# URDF to load when the command line gives no --urdf. Xacro is not expanded: run xacro first.
urdf: ../robots/demo/demo_arm.urdf

# MoveIt SRDF (optional): its <disable_collisions> pairs are dropped from the groups below.
srdf: ../robots/demo/demo_arm.srdf

# Folders searched for package://PKG/... URIs, before ROS_PACKAGE_PATH and AMENT_PREFIX_PATH's
# share/ folders. A folder either holds packages (FOLDER/PKG/...) or is the package itself (its
# name is PKG or its package.xml says <name>PKG</name>, as robots/demo does for demo_arm).
package_paths: [../robots/demo]
use_ros_env: true              # also search ROS_PACKAGE_PATH / AMENT_PREFIX_PATH (default true)

# Spheres, cylinders and capsules become polyhedra that CONTAIN the true shape and reach at most
# this far (metres) beyond it. Distances are therefore never larger than the true clearance, and
# smaller by at most the two bodies' errors. Default 0.001.
tolerance: 0.001

# Optional conservative simplification of every hull (the simplified hull contains the exact one;
# the bound it adds is reported per link). Give max_vertices (>= 8), tolerance (metres), or both.
# simplify:
#   max_vertices: 32
#   tolerance: 0.002

# A flat or single-triangle collision mesh is an error unless this is true.
allow_degenerate: false

# Size limits for each mesh file and body (bound the start-up time and memory; docs/reliability.md).
limits:
  max_file_bytes: 268435456    # 256 MiB
  max_vertices: 20000000       # triangle corners
  max_hull_points: 300000      # distinct points one body's hull is built from (after the interior cull)

# Explicit pairs: always monitored (exclude does not apply to them).
pairs:
  - [finger_left, base_link]

# Groups: every pair of the listed links (or `links: all`, every link with collision geometry),
# minus pairs joined by a joint (skip_adjacent, default true), minus the SRDF's
# disable_collisions (use_srdf, default true), minus `exclude` below.
groups:
  - name: arm
    links: all
    skip_adjacent: true
    use_srdf: true
    # Distance thresholds (metres, optional; docs/thresholds.md). Also on obstacles, and per pair
    # under a top-level `pair_thresholds: [{pair: [a, b], warn_distance: 0.1}]` (overrides key by key).
    # max_distance: 0.3    # pairs proven farther apart are not computed exactly (status FAR)
    # warn_distance: 0.05  # WARN in /diagnostics below this signed distance (default: the node's warn_distance)
    # stop_distance: 0.01  # ERROR in /diagnostics below this signed distance

# Pairs removed from the groups.
exclude:
  - [finger_left, finger_right]   # the closed gripper's fingers touch by design

# Static obstacles: a shape (box, sphere, cylinder, capsule or mesh) at `origin` in `frame`
# (a URDF link or `world`, where the robot's root link sits at the identity), monitored against
# the links in `against` (a list, or `all`). An obstacle against no link is not loaded.
obstacles:
  - name: table
    frame: world
    origin: {xyz: [0.0, 0.0, -0.025], rpy: [0, 0, 0]}
    geometry: {box: {size: [1.2, 0.8, 0.05]}}
    against: [forearm, wrist, finger_left, finger_right]
  - name: ball
    frame: world
    origin: {xyz: [0.35, 0.25, 0.3]}
    geometry: {sphere: {radius: 0.08}}
    against: all
  - name: post
    frame: world
    origin: {xyz: [-0.35, -0.3, 0.0], rpy: [0, 0, 0.2]}
    geometry: {mesh: {filename: ../robots/demo/meshes/post.stl}}
    against: [upper_arm, forearm, wrist]
