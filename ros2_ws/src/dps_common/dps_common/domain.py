"""ROS_DOMAIN_ID allocation on this machine (no rclpy).

Every tool of the suite (tests, scripts, benchmarks) claims its domain by holding an
exclusive flock on /tmp/dps-ros-domains/<id>.lock for as long as it uses the domain, so two
runs on one machine never share a domain (a shared domain mixes their messages). The shell
scripts use flock(1) with the same files (scripts/env.sh). A domain that a live process on
this machine was started on (ROS_DOMAIN_ID in its environment, read from /proc) is not
claimed either, lock or not: a node left running by a killed run, or a user's own node,
would answer another run's messages.
"""
import fcntl
import os
import random
import re

LOCK_DIR = os.environ.get("DPS_DOMAIN_LOCK_DIR", "/tmp/dps-ros-domains")
DOMAINS = range(1, 101)  # safe with Fast DDS port mapping


class DomainClaim:
    """A claimed domain; the claim lasts until release() or the process ends."""

    def __init__(self, domain, handle):
        self.domain = domain
        self._handle = handle

    def release(self):
        """Give the domain up (close the lock file); a second call does nothing."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


_DOMAIN_VAR = re.compile(rb"(?:^|\0)ROS_DOMAIN_ID=(\d+)(?:\0|$)")


def processes_on_domains(proc="/proc"):
    """Return {domain: [pid, ...]} of the live processes started with ROS_DOMAIN_ID set.

    Read from each process's initial environment (/proc/PID/environ); processes this user may
    not read are not seen. This process itself is left out.
    """
    found = {}
    own = os.getpid()
    try:
        pids = [int(n) for n in os.listdir(proc) if n.isdigit()]
    except OSError:
        return found
    for pid in pids:
        if pid == own:
            continue
        try:
            with open(os.path.join(proc, str(pid), "environ"), "rb") as f:
                m = _DOMAIN_VAR.search(f.read())
        except OSError:
            continue
        if m:
            found.setdefault(int(m.group(1)), []).append(pid)
    return found


def claim_domain(exclude=(), rng=None):
    """Claim a free domain in 1..100 (random order), skipping `exclude`.

    Free: its lock is free and no live process was started on it (processes_on_domains).
    """
    os.makedirs(LOCK_DIR, exist_ok=True)
    busy = set(exclude) | set(processes_on_domains())
    candidates = [d for d in DOMAINS if d not in busy]
    (rng or random.Random()).shuffle(candidates)
    for domain in candidates:
        handle = open(os.path.join(LOCK_DIR, f"{domain}.lock"), "a")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return DomainClaim(domain, handle)
    raise RuntimeError(f"no free ROS_DOMAIN_ID in 1..100 (locks in {LOCK_DIR})")


def ros_env(domain, base=None):
    """Environment for a child process: loopback-only DDS on `domain`, unbuffered output."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def claimed_domains():
    """Endless claims of fresh domains (each kept until the process ends), for benchmarks."""
    session = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    while True:
        yield claim_domain(exclude=(session,)).domain
