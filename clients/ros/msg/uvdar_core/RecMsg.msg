# UVDAR-COM's received-message layout (uvdar_core/RecMsg, docs/com.md): what the bridge
# publishes on ~received_messages_topic for each message the daemon decoded.
bool pl_carrying
int32 uav_id
float32 heading
int32 msg_type
float32[] payload
