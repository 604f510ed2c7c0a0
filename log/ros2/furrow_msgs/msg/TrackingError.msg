# Furrow's tracking error (its /tracking_error): eq. (5) of Xue, Dong & Yan (IFAC 2018) against
# the reference robot, and the signed distance to the path.

# Stamped with the pose the error was computed from; frame_id is the map frame.
std_msgs/Header header

# Along the robot's heading (m).
float64 x_e
# To the robot's left (m).
float64 y_e
# wrap(theta_r - theta) (rad).
float64 theta_e
# Distance from the robot to the reference robot (m).
float64 position_error
# Signed distance from the path, positive when the robot is left of it (m).
float64 cross_track
# Arc length of the robot's projection on the path (m).
float64 path_s
