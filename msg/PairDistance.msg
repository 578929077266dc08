# Minimum distance between two monitored bodies (robot links or static obstacles), computed
# exactly by QLDPA on the bodies' convex hulls. Points and normal are in the fixed frame of the
# enclosing PairDistanceArray's header.

# status: what `distance` means. Only SEPARATED .. CONTAINED carry a computed distance; for the
# others distance, signed_distance, points and normal are NaN, never a silent 0.
#
# Signed distance: signed_distance = distance when the hulls are apart or touching, and minus the
# penetration depth p when their interiors intersect (OVERLAPPING, CONTAINED). p is the length of
# the shortest translation of body_b that makes the interiors disjoint: translating body_b by
# p * normal separates the hulls. For every computed status, with a unit normal:
#     point_b - point_a = signed_distance * normal
uint8 STATUS_SEPARATED=0      # distance > 0; normal points from point_a to point_b
uint8 STATUS_TOUCHING=1       # boundaries meet (distance 0 to rounding); normal separates a from b
uint8 STATUS_OVERLAPPING=2    # interiors intersect; distance 0, signed_distance = -depth < 0; normal is the push-out
                              # direction of body_b (from a to b); point_a, point_b are the deepest points
uint8 STATUS_CONTAINED=3      # one hull inside the other (see a_inside_b); as OVERLAPPING: signed_distance = -depth,
                              # normal the push-out direction, point_a, point_b the deepest points
uint8 STATUS_POSE_MISSING=4   # a body's frame has no pose (yet) in the TF buffer
uint8 STATUS_POSE_STALE=5     # a body's pose is older than max_pose_age, or stamped max_future_stamp ahead of the clock,
                              # or superseded: a newer transform of its chain was refused (exit pose_superseded)
uint8 STATUS_NOT_COMPUTED=6   # not computed (see exit for why)
uint8 STATUS_FAR=7            # not computed exactly: a proven lower bound on the hull distance exceeds the pair's
                              # max_distance (distance_lower_bound holds it; docs/thresholds.md)

string body_a                 # link name, or obstacle name when body_a_is_obstacle
string body_b
bool body_a_is_obstacle
bool body_b_is_obstacle
uint8 status
bool a_inside_b               # with STATUS_CONTAINED: true if a lies inside b, false if b inside a
bool exact                    # signed_distance exact to floating-point accuracy (false: distance an upper bound, or
                              # depth only bounded: the true depth lies between its proven bounds)
string exit                   # branch that ended the query: global_minimum, common_point, ...

float64 distance              # metres, between the hulls (0 when they overlap or one contains the other)
float64 signed_distance       # metres: distance when apart or touching, -penetration depth when they overlap
geometry_msgs/Point point_a   # witness point on body_a (its deepest point in body_b when they overlap)
geometry_msgs/Point point_b   # witness point on body_b (its deepest point in body_a when they overlap)
geometry_msgs/Vector3 normal  # unit normal from body_a to body_b, every computed status (see the rule above)
float64 approximation_error   # metres: hulls may reach this much beyond the true geometry (sum of both)
float64 pose_age              # seconds from the oldest transform used to the time of evaluation (< 0: stale, stamped ahead)

# Work done by this query.
uint32 polygon_distances      # face-pair (polygon-polygon) distances evaluated
uint32 projections            # point-to-polyhedron projections
uint32 swap_iterations
uint32 descent_steps
bool warm_started             # started from the previous update's face pair
float64 distance_lower_bound  # metres, proven: distance >= it. FAR: the bounding-sphere bound; computed statuses:
                              # equal to distance; NaN otherwise

# Gradient row (node parameter publish_jacobians, or a query's with_jacobians; otherwise
# JACOBIAN_NONE with an empty row). Over the enclosing array's joint_names: the robot's
# independent joints, a mimic joint folded into its source (multiplier times its column).
#     jacobian[j] = d signed_distance / d q_j = normal . (J_b(point_b) - J_a(point_a))[:, j]
# J_a, J_b: translational Jacobians, in the array's frame, of the points fixed to body_a / body_b
# (zero for an obstacle that is not attached to a link; an obstacle whose frame is a link moves
# with it). The robot's root is taken as fixed: a moving base is not a column.
uint8 JACOBIAN_NONE=0           # no row: not asked for, or no signed distance (status not SEPARATED .. CONTAINED)
uint8 JACOBIAN_SMOOTH=1         # signed_distance is differentiable here: the row is its gradient
uint8 JACOBIAN_FEATURE_SWITCH=2 # the witness points are not unique (parallel faces or edges) and the row differs
                                # between them: signed_distance is not differentiable in the joints here; the row is
                                # the derivative for the reported points, one of its one-sided derivatives
uint8 JACOBIAN_INEXACT=3        # the distance is not exact (exact false): the row is of the reported points
uint8 JACOBIAN_UNAVAILABLE=4    # a link frame on a body's kinematic chain has no pose; the row is empty
uint8 jacobian_status
float64[] jacobian              # metres per radian (revolute, continuous) or per metre (prismatic)
float64 distance_rate           # m/s: jacobian . joint_velocities of the array; NaN unless every velocity a non-zero
                                # entry needs is known
