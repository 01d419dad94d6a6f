"""An executor spun on a thread of its own that stops when asked, within a bound.

`threading.Thread(target=executor.spin, daemon=True)` cannot be stopped from outside: after
`executor.shutdown()` the thread may still be inside spin, holding the GIL, while the node and the
context are destroyed under it (a hung test teardown, a node process that never exits). Spinner
instead calls `executor.spin_once(timeout_sec=period_s)` in a loop that checks a stop flag, so
stop() returns within about one period, and joins the thread before the caller destroys anything.
"""

from __future__ import annotations

import threading


class Spinner:
    """spin_once in a loop on a thread until stop(); use as a context manager or start()/stop()."""

    def __init__(self, executor, period_s: float = 0.05, name: str = "spinner"):
        self.executor, self.period_s = executor, float(period_s)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self.error: BaseException | None = None

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=self.period_s)
            except Exception as exc:  # noqa: BLE001  the context shut down under the loop: stop
                if not self._stop.is_set():
                    self.error = exc
                return

    def start(self) -> "Spinner":
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> bool:
        """Ask the loop to end and join it; True when the thread ended within timeout_s."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        return not self._thread.is_alive()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def __enter__(self) -> "Spinner":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
