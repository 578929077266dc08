# Scene of the node latency benchmark (examples/node_latency.rs): the demo arm of
# config/demo_pairs.yaml with four extra static obstacles, so that the node monitors exactly
# 50 pairs (the load the latency target "p99 under 1 ms at 1 kHz with 50 pairs" is stated for).
# It exists only for that benchmark; config/demo_pairs.yaml stays the demo's scene.
# Check the pair count with:
#   cargo run --release -- hull --config config/bench_50_pairs.yaml
# (last lines: "pairs: 50 (...)"). Relative paths are relative to this file's folder.
#
# Pair budget: 11 link-link pairs + 1 explicit pair (as in the demo), 14 obstacle pairs of the
# demo obstacles (table 4, ball 7, post 3), and 24 here: shelf 7 + pillar 7 + bin 7 + pipe 3.
# The extra obstacles are placed around the arm's workspace (0.2-0.6 m from the base), so that
# along the benchmark trajectory some pairs come close and others stay far, as in a real cell.

urdf: ../robots/demo/demo_arm.urdf
srdf: ../robots/demo/demo_arm.srdf
package_paths: [../robots/demo]
use_ros_env: false             # the benchmark must not depend on the caller's ROS environment
tolerance: 0.001
allow_degenerate: false

pairs:
  - [finger_left, base_link]

groups:
  - name: arm
    links: all
    skip_adjacent: true
    use_srdf: true

exclude:
  - [finger_left, finger_right]   # the closed gripper's fingers touch by design

obstacles:
  # --- the demo's obstacles (config/demo_pairs.yaml), unchanged: 14 pairs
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
  # --- added for the benchmark: 24 pairs
  - name: shelf                  # a board above and in front of the arm: 7 pairs
    frame: world
    origin: {xyz: [0.45, -0.2, 0.55], rpy: [0, 0, 0.4]}
    geometry: {box: {size: [0.3, 0.5, 0.03]}}
    against: all
  - name: pillar                 # a vertical cylinder behind the arm: 7 pairs
    frame: world
    origin: {xyz: [-0.3, 0.35, 0.4]}
    geometry: {cylinder: {radius: 0.06, length: 0.8}}
    against: all
  - name: bin                    # a box on the table beside the arm: 7 pairs
    frame: world
    origin: {xyz: [0.1, 0.4, 0.1], rpy: [0, 0, -0.3]}
    geometry: {box: {size: [0.25, 0.18, 0.2]}}
    against: all
  - name: pipe                   # a horizontal capsule overhead: 3 pairs (the upper links)
    frame: world
    origin: {xyz: [0.0, -0.45, 0.7], rpy: [0, 1.5707963267948966, 0]}
    geometry: {capsule: {radius: 0.04, length: 0.9}}
    against: [upper_arm, forearm, wrist]
