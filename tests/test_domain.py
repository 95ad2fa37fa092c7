"""dps_common.domain: a run never claims a ROS domain another run or a live process uses."""
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
from dps_common import domain as dom

ENV_SH = Path(__file__).resolve().parents[1] / "scripts" / "env.sh"


@pytest.fixture
def lock_dir(tmp_path, monkeypatch):
    """Locks in a directory of this test's own (no other run's claims interfere)."""
    monkeypatch.setattr(dom, "LOCK_DIR", str(tmp_path))
    return tmp_path


def _two_idle_domains():
    busy = set(dom.processes_on_domains())
    free = [d for d in dom.DOMAINS if d not in busy]
    return random.sample(free, 2)


def _all_but(*keep):
    return tuple(d for d in dom.DOMAINS if d not in keep)


def test_a_held_claim_is_not_handed_out_again(lock_dir):
    a, b = _two_idle_domains()
    first = dom.claim_domain(exclude=_all_but(a, b))
    second = dom.claim_domain(exclude=_all_but(a, b))
    assert {first.domain, second.domain} == {a, b}
    with pytest.raises(RuntimeError, match="no free ROS_DOMAIN_ID"):
        dom.claim_domain(exclude=_all_but(a, b))
    first.release()
    assert dom.claim_domain(exclude=_all_but(a, b)).domain == first.domain
    second.release()


def test_a_domain_a_live_process_was_started_on_is_not_claimed(lock_dir):
    a, b = _two_idle_domains()
    env = dict(os.environ, ROS_DOMAIN_ID=str(a))
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], env=env)
    try:
        assert sleeper.pid in dom.processes_on_domains().get(a, [])
        got = {dom.claim_domain(exclude=_all_but(a, b), rng=random.Random(i)).domain
               for i in range(20)}     # each claim is released when its object goes
        assert got == {b}, f"claimed domain {a}, on which pid {sleeper.pid} runs"
    finally:
        sleeper.kill()
        sleeper.wait()
    assert sleeper.pid not in dom.processes_on_domains().get(a, [])


def test_processes_on_domains_reads_each_environment(tmp_path):
    for pid, environ in ((11, b"A=1\0ROS_DOMAIN_ID=42\0B=2\0"), (12, b"ROS_DOMAIN_ID=7"),
                         (13, b"MY_ROS_DOMAIN_ID=9\0"), (14, b"")):
        (tmp_path / str(pid)).mkdir()
        (tmp_path / str(pid) / "environ").write_bytes(environ)
    (tmp_path / "self").mkdir()
    assert dom.processes_on_domains(proc=str(tmp_path)) == {42: [11], 7: [12]}


def test_env_sh_skips_held_domains_and_domains_in_use(lock_dir):
    """scripts/env.sh claims the same way: with all but a and b held and a process on a, b."""
    a, b = _two_idle_domains()
    held = []
    while True:                 # every other domain held (or in use by a process already)
        try:
            held.append(dom.claim_domain(exclude=(a, b)))
        except RuntimeError:
            break
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    env["DPS_DOMAIN_LOCK_DIR"] = str(lock_dir)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"],
                               env=dict(env, ROS_DOMAIN_ID=str(a)))
    try:
        got = set()
        for _ in range(8):
            res = subprocess.run(["bash", "-c", f". {ENV_SH} >/dev/null && echo $ROS_DOMAIN_ID"],
                                 env=env, capture_output=True, text=True, timeout=60)
            assert res.returncode == 0, res.stderr
            got.add(int(res.stdout.split()[-1]))
        assert got == {b}, f"env.sh claimed domain {a}, on which pid {sleeper.pid} runs"
    finally:
        sleeper.kill()
        sleeper.wait()
        for claim in held:
            claim.release()
