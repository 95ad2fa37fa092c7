# The internal state of a controller after one step (adaptive parameters, integrators,
# filter states, the node's hold memory), for a restarted controller of a redundant pair to
# take over (service GetControllerState). Versioned: a reader refuses a layout it does not
# know.
uint32 LAYOUT_VERSION=1
# The layout of this message (LAYOUT_VERSION of the writer).
uint32 layout_version
# The version of the law's state (dps_control.controllers STATE_VERSION).
uint32 state_version
# The law, e.g. rafc.
string law
# Canonical JSON of what must be equal to take the state over: law, dt, nominal vessel,
# gains, actuation. A reader with a different configuration refuses the state.
string config
# The last step whose update is complete in this state (-1: none yet).
int64 step
# The state's arrays, in order: array i is called names[i] and has ndims[i] dimensions; dims
# holds every array's shape one after the other, data every array's values (row-major, as
# float64; integer counters are exact below 2^53).
string[] names
uint32[] ndims
uint32[] dims
float64[] data
