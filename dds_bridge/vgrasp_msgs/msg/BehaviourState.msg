# The control client's behaviour, as dds_bridge publishes it on <robot>/behaviour.
# header.frame_id is <robot>/pelvis; header.stamp the status's time on the bridge's clock.
std_msgs/Header header
string state                 # WAIT_TARGET TRACK APPROACH SEARCH REACH CLOSE LIFT DONE UNREACHABLE LOST FAILED HELD ABORTED
string reason                # why the last state change
bool finished                # the behaviour has ended
float64 robot_time_s         # the robot's clock
uint64 steps_done
uint32 steps_queued
uint64 steps_commanded
WalkStep[] planned_steps     # the newest step command (the first is under way or next)
bool has_gaze_error
float64 gaze_error_x         # normalised image coordinates (x/z, y/z) of the predicted marker
float64 gaze_error_y
