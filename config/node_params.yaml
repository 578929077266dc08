# Parameters of link_distance_monitor_node, with their defaults.
# `/**` applies them to the node whatever its name and namespace; replace it with the node's
# fully qualified name (e.g. /robot1/link_distance_monitor) to target one instance.
# `ros2 param describe /link_distance_monitor <name>` shows the same descriptions.
# Write doubles with a decimal point (0.0, not 0) to stay portable: rclcpp nodes reject an
# integer for a double parameter (this node accepts it).
/**:
  ros__parameters:
    # Robot and scene (read-only: fixed at start-up).
    urdf_file: ""                 # URDF path, used first; "" = the config's urdf:, else robot_description_topic
    config_file: ""               # pairs YAML (which link pairs to monitor); required
    fixed_frame: ""               # frame of the results; "" = the URDF root link
    use_joint_states: false       # poses from joint_states + URDF kinematics instead of /tf

    # Inputs (read-only; --ros-args -r remaps apply on top of these names).
    tf_topic: /tf
    tf_static_topic: /tf_static
    joint_states_topic: /joint_states
    robot_description_topic: /robot_description

    # Output (changeable at run time with ros2 param set).
    publish_rate: 0.0             # Hz; 0.0 = publish on every complete pose update
    max_pose_age: 0.5             # s; older poses make a pair POSE_STALE; 0.0 = never
    max_future_stamp: 2.0         # s; poses stamped this far ahead of the clock: POSE_STALE; 0.0 = never
    publish_markers: true         # MarkerArray lines between closest points
    marker_hulls: false           # also draw the convex hulls
    marker_max_distance: 0.5      # m; line colour goes red (0) to green (this distance)
    warn_distance: 0.0            # m; closer pairs are WARN in /diagnostics; 0.0 = off (a pair's own warn_distance wins)
    publish_threshold: .inf       # m; publish only pairs with signed distance below it (FAR pairs left out); .inf = all
    diagnostics_rate: 1.0         # Hz

    # QLDPA (changeable at run time).
    warm_start: true              # start each query from the previous update's face pair
    eps: 1.0e-12                  # m; convergence threshold of the swap steps
    max_descent_steps: 100000     # safety bound per query
    max_swap_iterations: 10000    # safety bound per query

    # Gradient rows d(signed_distance)/dq per pair, for controllers (read-only; see README).
    # Under /tf input, /joint_states is then also read, for joint velocities only.
    publish_jacobians: false

    use_sim_time: false           # launch files pass it to every node
