# Liveness and health of one controller of a redundant pair (topic controller/heartbeat in
# the controller's namespace), published every heartbeat_period_s of wall time.
std_msgs/Header header
# The controller's name in the pair ("a" or "b").
string name
# Identifies this process's run of the controller (changes when it is restarted).
uint64 incarnation
# Heartbeats sent by this incarnation so far.
uint64 sequence
# The last step it answered (-1: none yet).
int64 last_step
# False: it reports itself unfit to be online (detail says why).
bool healthy
# True once its state is the pair's: answered every step from the start, or took the
# online controller's state (rejoin) and every step since.
bool synced
# One line: why unhealthy or not synced ("" when both are fine).
string detail
