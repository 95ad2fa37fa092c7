# State of the command selector of a redundant controller pair (dps_control command_selector,
# topic selector/status). Published at every change: the start, a changeover, a standby lost
# or ready again. Controller names are the pair's members, "a" and "b".
std_msgs/Header header
# The step at which the change took effect (a changeover: the first step forwarded from the
# new online controller); header.stamp is that step's time (step * dt).
uint64 step
# start | changeover | standby_lost | standby_ready | diverged
string event
# changeover, standby_lost: missed (no answer within the deadline), heartbeat (none within
# its timeout), nonfinite (a NaN/Inf tau), out_of_limits (tau beyond tau_min/tau_max),
# unhealthy (the controller reported itself unhealthy); standby_ready: ready, rejoined
# (a restarted controller that took the online one's state), recovered; otherwise "".
string reason
# The controller whose tau is forwarded as `tau` from `step` on.
string online
# The controller ready to take over ("" when none).
string standby
# changeover: the controller that was online before; standby_lost/_ready: the one concerned.
string subject
# changeover: states the plant ran on the last tau forwarded before the change (realtime;
# 0 in lockstep, where the plant waits for the answer).
uint32 held_steps
# Changeovers so far in this run.
uint32 changeovers
# One line: what the selector saw.
string detail
