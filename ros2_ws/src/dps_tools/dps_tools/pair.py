"""The redundant controller pair of a run_case run (``--redundant``, case 4): nodes, restarts.

``pair_commands`` turns the run's one controller command into two, ``controller_a`` and
``controller_b`` (the same executable, law and parameters, each in its namespace, taking the
run's `state`, `reference` and `thrusters/allocation`, with its own controller faults), and
adds the ``command_selector`` that forwards the online one's answer as `tau`. A --params
file's section of the controller node applies to both (``pair_params`` copies it under the
namespaced names, which ROS matches exactly).

``PairWatch`` keeps the pair up during the run: a member whose process ends (a crash, a
SIGKILL) is named with its exit status and the simulated time and started again with
``rejoin:=true`` and without its crash fault, at most MAX_RESTARTS times, once the selector
has said it is out; it takes the online member's state and becomes the standby. Only when
no member is left does the run fail. (In a composed run the members share one process:
nothing to restart.)

In lockstep the plant waits for every answer, so the selector's wall-time deadlines decide
how soon a silent member is noticed, not at which step: ``selector_command`` gives a
lockstep run LOCKSTEP_DEADLINES instead of the realtime defaults (0.3 s heartbeat, 0.5 s
answer), so that a process of a loaded host that stalls (0.38 s at the first step, seen on
the 2-core VM) changes nothing; PairWatch restarts a crashed member only after the
selector said it is out, so its new incarnation (whose first heartbeat came 1.0-1.8 s
after the kill there) cannot be seen first. A deadline the run's ROS arguments give the
selector (-p, a --params file section that applies to it) wins.
"""
import math
import time
from pathlib import Path

import yaml
from dps_common import yamlio
from dps_common.faults import PAIR, controller_faults, format_fault
from dps_common.overrides import origins
from dps_common.topics import THRUST_ALLOCATION, pair_namespace

__all__ = ["MEMBERS", "MAX_RESTARTS", "LOCKSTEP_DEADLINES", "pair_commands", "pair_params",
           "selector_command", "restart_command", "PairWatch"]

#: run_case labels of the members, by pair name
MEMBERS = {name: pair_namespace(name) for name in PAIR}
MAX_RESTARTS = 3
#: the command selector's deadlines in a lockstep run (s of wall time; see above)
LOCKSTEP_DEADLINES = {"heartbeat_timeout_s": 2.0, "answer_timeout_s": 3.0}
SELECTOR = "command_selector"
#: wall s after a member's exit to restart it even if the selector said nothing of it
NOTICE_WAIT_S = 10.0


def pair_params(params, node, out):
    """Path of a params file giving ``node``'s sections of ``params`` to both members, or None.

    ``params``: the --params file (or None); ``node``: the controller's node name.
    """
    if not params:
        return None
    data = yaml.safe_load(Path(params).read_text()) or {}
    mine = {k: v for k, v in data.items() if str(k).lstrip("/") == node}
    if not mine:
        return None
    pair = {f"/{MEMBERS[n]}/{node}": section for n in PAIR for section in mine.values()}
    path = Path(out) / "params_pair.yaml"
    path.write_text(yamlio.dump(pair))
    return str(path)


def pair_commands(cmd, node, args, faults, out):
    """[(label, ROS node name, command)] of the pair and its selector.

    ``cmd``: the single controller's command (executable and its ROS arguments);
    ``faults``: the run's faults (each member gets its own controller faults).
    """
    exe, ros = cmd[0], list(cmd[1:])
    state = "/state_estimate" if args.observer else "/state"
    extra = pair_params(args.params, node, out)
    members = []
    for name in PAIR:
        mine = controller_faults(faults, name)
        remaps = ["-r", f"__ns:=/{MEMBERS[name]}", "-r", f"state:={state}",
                  "-r", "reference:=/reference",
                  "-r", f"{THRUST_ALLOCATION}:=/{THRUST_ALLOCATION}"]
        members.append((MEMBERS[name], f"/{MEMBERS[name]}/{node}",
                        [exe, *ros, *remaps, "-p", f"pair_name:={name}",
                         "-p", "wrench_every:=0",
                         *(["--params-file", extra] if extra else []),
                         *(["-p", "faults:=[" + ",".join(f"'{format_fault(f)}'"
                                                         for f in mine) + "]"]
                           if mine else [])]))
    return members


def selector_command(executable, ros, args, lean):
    """(label, node name, command) of the command selector (lockstep: LOCKSTEP_DEADLINES).

    A deadline the run's own ROS arguments already give the selector (a -p rule, a section
    of a --params file that applies to it) is left as given.
    """
    cmd = [executable("dps_control", SELECTOR), *ros,
           *(["-r", "state:=state_estimate"] if args.observer else []),
           *(["-p", "wrench_every:=0"] if lean else [])]
    given, _ = origins(cmd, SELECTOR)
    deadlines = [] if args.rate else [a for k, v in LOCKSTEP_DEADLINES.items()
                                      if k not in given for a in ("-p", f"{k}:={v}")]
    return "selector", SELECTOR, cmd + deadlines


def restart_command(cmd):
    """Return a member's command to start it again: no faults, ``rejoin:=true``."""
    out, skip = [], False
    for i, arg in enumerate(cmd):
        if skip:
            skip = False
            continue
        if arg == "-p" and i + 1 < len(cmd) and cmd[i + 1].startswith("faults:="):
            skip = True
            continue
        out.append(arg)
    return out + ["-p", "rejoin:=true"]


class PairWatch:
    """Restart a pair member whose process ended (see the module docstring).

    A member is restarted once the selector has said it is out (a selector/status
    ``changeover`` or ``standby_lost`` naming it, after its exit; ``on_status``), at the
    latest NOTICE_WAIT_S after the exit: a restarted incarnation's first heartbeat would
    otherwise race the selector's heartbeat deadline and decide the changeover's reason.
    """

    def __init__(self, sup, say):
        self.sup, self.say = sup, say
        self.restarts = {label: 0 for label in MEMBERS.values()}
        self.out = set()          # members given up on
        self.ended = {}           # label -> (monotonic s of the exit seen, what to say)
        self.said_out = {}        # label -> monotonic s of the selector's last notice

    def on_status(self, msg):
        """Take a selector/status message (dps_msgs/SelectorStatus)."""
        if msg.event in ("changeover", "standby_lost") and msg.subject in MEMBERS:
            self.said_out[MEMBERS[msg.subject]] = time.monotonic()

    def pending(self, label):
        """Whether member ``label`` ended and is not to be counted as lost (given up, waiting)."""
        return label in self.out or label in self.ended

    def check(self):
        """Handle ended members; return the entry of the last one when none is left."""
        procs = self.sup.procs
        for i, (label, names, proc, log) in enumerate(procs):
            if label not in self.restarts or label in self.out or proc.poll() is None:
                continue
            code = proc.returncode
            others = [p for lab, _, p, _ in procs if lab in self.restarts and lab != label
                      and lab not in self.out and p.poll() is None]
            status = f"signal {-code}" if code < 0 else f"code {code}"
            text = f"{label} exited ({status}) at t = {self.sup.sim_t:.1f} s"
            if not others:
                self.out.add(label)
                self.ended.pop(label, None)
                return label, names, code, log
            if self.restarts[label] >= MAX_RESTARTS:
                self.out.add(label)
                self.ended.pop(label, None)
                self.say(f"{text}; restarted {MAX_RESTARTS} times already: the pair goes "
                         f"on with one controller")
                continue
            at, text = self.ended.setdefault(label, (time.monotonic(), text))
            if self.said_out.get(label, -math.inf) < at and time.monotonic() - at < \
                    NOTICE_WAIT_S:
                continue              # the selector has not yet said it is out
            del self.ended[label]
            self.restarts[label] += 1
            self.say(f"{text}; the pair goes on; restarting it (it takes the online "
                     f"controller's state, then stands by)")
            cmd = restart_command(self.sup.commands[label])
            self.sup.commands[label] = cmd
            del procs[i]
            self.sup._start(label, names, cmd, append=True)
            return None
        return None
