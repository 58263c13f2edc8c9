# Choose the target colour of a vision server through dds_bridge (<robot>/<camera>/set_target).
# Answered on <robot>/<camera>/command_result with the same request_id.
uint8 MODE_PICK=1            # the operator's click at (u_px, v_px) of the latest frame
uint8 MODE_HSV=2             # an HSV range in OpenCV's scale (hue 0..179; hue_min > hue_max wraps)
uint64 request_id
string auth_token            # the bridge's --command-token-file, when it was started with one
uint8 mode
float64 u_px
float64 v_px
uint32 patch_radius_px       # 0 = the server's default
uint32 hue_min
uint32 hue_max
uint32 sat_min
uint32 sat_max
uint32 val_min
uint32 val_max
