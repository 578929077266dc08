# Minimum distances of the monitored pairs at one instant.
# header.stamp: time of the poses used (the oldest transform they were composed from);
# header.frame_id: the fixed frame all points and normals are expressed in.
std_msgs/Header header
PairDistance[] pairs
int32 closest_index           # index in pairs of the smallest computed signed_distance (deepest overlap); -1 if none
float64 compute_time          # seconds spent computing all pairs
