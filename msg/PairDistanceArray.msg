# Minimum distances of the monitored pairs at one instant.
# header.stamp: time of the poses used (the oldest transform they were composed from);
# header.frame_id: the fixed frame all points and normals are expressed in.
std_msgs/Header header
PairDistance[] pairs
int32 closest_index           # index in pairs of the smallest computed signed_distance (deepest overlap); -1 if none
float64 compute_time          # seconds spent computing all pairs

# The joints of the pairs' gradient rows (empty unless rows were asked for): the robot's
# independent joints in URDF order, mimic joints folded in.
string[] joint_names
float64[] joint_positions     # where the robot was: from /joint_states under joint-state input; otherwise read off
                              # the link poses used (the transforms robot_state_publisher sends are the joint origin
                              # times the joint's motion); the positions asked for in a joint-position query. NaN
                              # where it cannot be told. A rotation read off poses is in (-pi, pi], moved by 2 pi
                              # into the joint's limits when only that is within them.
float64[] joint_velocities    # from the newest /joint_states (NaN where it gave none); empty when none is known
