"""Worker plugin of the local cluster (imports distributed, so loaded only when a cluster starts)."""

from __future__ import annotations

import signal
from typing import Any

from distributed import WorkerPlugin


class IgnoreInterrupt(WorkerPlugin):
    """Ctrl-C is the client's to handle.

    A terminal's Ctrl-C reaches every process of its group; the client
    cancels the tasks and closes the cluster, so the local workers ignore
    the signal instead of each dying with a traceback.
    """

    name = "catenaria-ignore-sigint"

    def setup(self, worker: Any) -> None:
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the main thread of the worker process
            pass
