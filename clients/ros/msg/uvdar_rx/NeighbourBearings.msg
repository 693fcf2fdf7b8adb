# One camera frame of the uvdar-rx daemon: every tracked LED with its bearings.
# header.stamp is the frame's trigger edge (CLOCK_REALTIME), header.frame_id the camera's
# optical frame.
std_msgs/Header header
string body_frame_id                  # the frame of every bearing_body
uint16 camera_id                      # the daemon's camera id
uint64 trigger_seq                    # the daemon's trigger sequence number of this frame
bool gap_before                       # triggers were missed just before this frame
uvdar_rx/NeighbourBearing[] neighbours
