# The answer to a SetTarget or BehaviourCommand: the server's Ack (ok, with its detail) or
# its Error, or why the bridge refused to forward it (no token, wrong token, not connected).
std_msgs/Header header
uint64 request_id
bool ok
string detail
