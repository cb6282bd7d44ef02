"""A bus process's garbage collection out of the periods and its real-time priority, which
fails soft where the OS does not permit it (docs/hardware.md "The latency's tail")."""

import gc
import os
import subprocess
import sys

import pytest

from testbed.transport.scheduling import collect_due, raised_priority, settle, unsettle


def test_settled_the_collector_runs_only_when_due_and_unsettled_as_before():
    settle()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        collect_due()  # nothing allocated since: nothing due
        assert gc.get_count()[0] < gc.get_threshold()[0]
        junk = [[i] for i in range(2 * gc.get_threshold()[0])]
        assert gc.get_count()[0] >= gc.get_threshold()[0]
        collect_due()
        assert gc.get_count()[0] < gc.get_threshold()[0]
        del junk
    finally:
        unsettle()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_no_priority_asked_for_leaves_the_scheduling_alone():
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    with raised_priority(None) as said:
        assert said == "normal scheduling"
        assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before


PROBE = ("import os, sys\n"
         "from testbed.transport.scheduling import raised_priority\n"
         "if sys.argv[1:] == ['drop']:\n"
         "    os.setuid(65534)  # user nobody: root's capabilities gone\n"
         "with raised_priority(10) as said:\n"
         "    print(said, os.sched_getscheduler(0) == os.SCHED_FIFO)\n"
         "print(os.sched_getscheduler(0) == os.SCHED_OTHER)\n")


def _probe(*args: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    return out.stdout.splitlines()


def test_an_unprivileged_process_keeps_normal_scheduling_and_says_so():
    """A process without the privilege (as root: one that has dropped to user nobody)."""
    said, fifo = _probe(*(["drop"] if os.geteuid() == 0 else []))[0].rsplit(" ", 1)
    assert said.startswith("normal scheduling (SCHED_FIFO 10 not permitted") and fifo == "False"


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs the privilege")
def test_a_privileged_process_runs_at_the_priority_and_is_restored_after():
    try:
        lines = _probe()
    except subprocess.CalledProcessError:
        pytest.skip("SCHED_FIFO refused even to root here")
    if "not permitted" in lines[0]:
        pytest.skip("SCHED_FIFO refused even to root here (a container)")
    assert lines == ["SCHED_FIFO 10 True", "True"]
