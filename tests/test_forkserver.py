"""A stopped parallel render says one line: the resource tracker the forkserver starts
cleans up the semaphores the stopped process leaves, without a warning of its own."""
import subprocess
import sys

SCRIPT = """
import multiprocessing, os
from lbganim.video.forkserver import prestart_local_workers
prestart_local_workers()
lock = multiprocessing.get_context("forkserver").Lock()  # a semaphore the tracker knows of
os._exit(0)  # gone without unregistering it, as a stopped render is
"""


def test_a_stop_leaves_no_resource_tracker_warning():
    # the tracker shares the pipes: their end comes once it has cleaned up and exited too
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0
    assert "leaked semaphore" not in err and err.strip() == "", err
