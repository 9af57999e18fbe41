"""Tearing rclpy down with a time limit.

Why: Fast DDS 2.14 can deadlock while a participant is torn down.  Seen with gdb after a
realtime run: the main thread destroying a DataWriter waited for the DDS event thread,
which waited for the discovery lock held by a receive thread that was removing a
participant that had just exited -- and that receive thread waited for the event thread.
The process then hangs for good, deaf to SIGTERM (Python runs signal handlers only
between bytecodes).  Run in a helper thread, the teardown can be given up on: the
caller reports it and leaves with ``os._exit``, its work being done.
"""

from __future__ import annotations

import threading
from typing import Callable

#: How long a teardown may take before it is given up, s.
TEARDOWN_TIMEOUT_S = 10.0


def finish_within(teardown: Callable[[], None], timeout_s: float = TEARDOWN_TIMEOUT_S) -> bool:
    """Run ``teardown`` in a daemon thread; True if it returned (or raised) within
    ``timeout_s``, False if it is still running then (it is left behind)."""
    worker = threading.Thread(target=teardown, name="dds_teardown", daemon=True)
    worker.start()
    worker.join(timeout_s)
    return not worker.is_alive()
