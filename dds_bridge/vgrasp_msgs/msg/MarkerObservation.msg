# One processed camera frame of a vgrasp vision server, as dds_bridge publishes it on
# <robot>/<camera>/marker. header.stamp is the frame's capture time on the bridge's
# clock; header.frame_id the camera's optical frame (<robot>/<camera>_optical_frame).
uint8 STATUS_FOUND=1
uint8 STATUS_LOST=2
uint8 STATUS_AMBIGUOUS=3     # the pose and pose_alternative explain the corners about as well
std_msgs/Header header
uint64 frame_sequence        # strictly increasing per vision server run
uint8 status
string lost_reason           # why not FOUND (LOST only)
MarkerCorner[] corners       # exactly 4 when FOUND or AMBIGUOUS
geometry_msgs/PoseWithCovariance pose   # X_CO: the marker O in the camera frame C (FOUND, AMBIGUOUS)
geometry_msgs/Pose pose_alternative     # the other pose solution, when the corners admit one
float64 reprojection_rms_px
float64 alternative_rms_px
float64 ambiguity_ratio
float64 marker_side_m
float64 bridge_latency_s     # capture to publication on DDS
