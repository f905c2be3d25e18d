"""processes.py: whether the process behind a lock or a temporary file is alive,
keep_freed_memory (large temporaries reuse freed heap instead of new pages) and OpenBLAS's idle
threads told to sleep before numpy loads."""

import os
import platform
import subprocess
import sys

import pytest

from fastplan_cli.processes import alive

CHURN = """
import resource, sys
import numpy as np
if sys.argv[1] == "keep":
    from fastplan_cli.processes import keep_freed_memory
    keep_freed_memory()
x = np.ones((241, 1000), dtype=complex)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(30):
    a, b, c = -x, 2.0 * x, x + 1.0      # three 3.9 MB temporaries alive at once
    del a, b, c
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def test_alive_tells_a_running_process_from_one_that_ended():
    assert alive(os.getpid()) and alive(os.getppid())
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()                         # reaped: its pid names no process
    assert not alive(child.pid)


def test_a_pid_the_kernel_cannot_be_asked_about_counts_as_alive():
    assert alive(2 ** 70)


def _faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", CHURN, mode], capture_output=True, text=True,
                         check=True)
    return int(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc",
                    reason="mallopt is glibc's")
def test_freed_temporaries_are_reused_without_page_faults():
    default, kept = _faults("default"), _faults("keep")
    # By default each round maps its three arrays afresh (about 3 x 950 pages); kept, only
    # the first round touches new pages.
    assert default > 20_000
    assert kept < 0.2 * default


def test_idle_blas_threads_sleep_keeps_a_timeout_already_set(monkeypatch):
    from fastplan_cli import processes
    monkeypatch.delenv("OPENBLAS_THREAD_TIMEOUT", raising=False)
    processes.idle_blas_threads_sleep()
    assert os.environ["OPENBLAS_THREAD_TIMEOUT"] == "4"
    monkeypatch.setenv("OPENBLAS_THREAD_TIMEOUT", "28")
    processes.idle_blas_threads_sleep()
    assert os.environ["OPENBLAS_THREAD_TIMEOUT"] == "28"


def test_the_cli_sets_the_timeout_before_numpy_loads():
    code = ("import os, sys\nfrom fastplan_cli.cli import main\n"
            "assert 'numpy' not in sys.modules\n"
            "os.environ.pop('OPENBLAS_THREAD_TIMEOUT', None)\n"
            "main(['schema'], standalone_mode=False)\n"
            "import numpy\nprint(os.environ['OPENBLAS_THREAD_TIMEOUT'], file=sys.stderr)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stderr.strip().splitlines()[-1] == "4"
