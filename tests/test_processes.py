"""Whether the process behind a lock or a temporary file is alive."""

import os
import subprocess
import sys

from fastplan_cli.processes import alive


def test_alive_tells_a_running_process_from_one_that_ended():
    assert alive(os.getpid()) and alive(os.getppid())
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()                         # reaped: its pid names no process
    assert not alive(child.pid)


def test_a_pid_the_kernel_cannot_be_asked_about_counts_as_alive():
    assert alive(2 ** 70)
