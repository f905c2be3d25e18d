"""Process-level settings: child processes that end with their parent (Linux; a batch worker
or the chunk process whose parent is killed, SIGKILL or out of memory, must not live on as an
orphan), whether the process that left a lock or a temporary file is still alive, the
allocator's thresholds (glibc) and how long OpenBLAS's idle threads spin."""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3          # mallopt parameters (glibc malloc.h)
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024              # glibc's largest (64-bit)
TRIM_THRESHOLD_BYTES = 128 * 1024 * 1024
BLAS_THREAD_TIMEOUT = "4"   # OpenBLAS: an idle thread spins 2^4 cycles, then sleeps (default 2^28)


def die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to send SIGTERM to this process when its parent ends (prctl
    PR_SET_PDEATHSIG; Linux only, elsewhere nothing), and end now if ``parent_pid`` has
    already gone."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(143)


def keep_freed_memory() -> None:
    """Let glibc's malloc serve arrays of up to MMAP_THRESHOLD_BYTES from its heap and keep
    up to TRIM_THRESHOLD_BYTES of freed heap (mallopt; Linux with glibc only, elsewhere
    nothing). By default every array above a few MB is a fresh mapping and freed memory at
    the heap's top is returned as soon as it passes twice that, so the searches' large
    temporaries (a vibration trace's (frequencies, steps) weights, the stencil points'
    kinematics) fault in new pages on every call: validating drift.yaml took 113 000 page
    faults, 18 000 with this. The numbers computed are the same; the fork children (the chunk
    process, batch workers) inherit it."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        libc = ctypes.CDLL(None)
        libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
        libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    except (OSError, AttributeError):
        pass


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists: signal 0 reaches it, or it is someone else's
    (permission refused), or the number cannot be asked about (too large for the kernel),
    which callers treat as alive so as to leave its files alone."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True


def idle_blas_threads_sleep() -> None:
    """Ask OpenBLAS (numpy's BLAS) to put its idle threads to sleep at once instead of
    spinning for about 0.1 s after every product (OPENBLAS_THREAD_TIMEOUT, unless already
    set). The planner makes thousands of small products; on two busy cores the spinning
    thread took the core the planner needed (validating drift.yaml: 2.75 s of CPU, 1.45 s
    with this). The threads and their split of the work are the same, so are the numbers.
    Takes effect only before numpy is first imported."""
    os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", BLAS_THREAD_TIMEOUT)
