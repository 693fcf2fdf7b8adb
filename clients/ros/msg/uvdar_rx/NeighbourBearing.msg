# One tracked LED in one camera frame, as the uvdar-rx daemon reported it.
int16 UNKNOWN = -1

uint32 track_id                       # stable while the daemon tracks the LED
int16 signal_id                       # decoded signal ID (line of the code file), or UNKNOWN
int16 target_id                       # the neighbour the signal belongs to, or UNKNOWN
float32 confidence                    # 0..1: margin of the best code over the runner-up
float32 x                             # sub-pixel image position (px, origin top-left)
float32 y
geometry_msgs/Vector3 bearing_camera  # unit vector in header.frame_id (x right, y down, z forward)
geometry_msgs/Vector3 bearing_body    # unit vector in body_frame_id (from the daemon's extrinsics)
uint16 peak                           # peak intensity (sensor units)
bool predicted                        # not detected in this frame: the tracker's prediction
uint32 age_frames                     # frames since the track was born
