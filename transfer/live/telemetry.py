"""What a live session tells while it runs: batches of metric points sent to its MLflow run from a thread of their
own (:class:`MetricsSender`), so that the tracking store's latency never holds up the reading of the port."""
from __future__ import annotations

import queue
import threading

__all__ = ["MetricsSender"]


class MetricsSender:
    """Sends batches of metric points to the MLflow run from a thread of its own: a batch of a few hundred points
    takes ~0.1 s on the sqlite store, which would hold up the reading of the port (frames would wait, not be lost).
    :meth:`close` sends what is queued and re-raises the first error the thread met."""

    def __init__(self, run):
        self.run = run
        self.queue: queue.Queue = queue.Queue()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._work, name="live-mlflow", daemon=True)
        self.thread.start()

    def _work(self) -> None:
        while True:
            batch = self.queue.get()
            if batch is None:
                return
            if self.error is None:
                try:
                    self.run.log_points(batch)
                except Exception as e:  # reported at close
                    self.error = e

    def send(self, points: list) -> None:
        if points:
            self.queue.put(points)

    def close(self, timeout_s: float = 60.0) -> None:
        self.queue.put(None)
        self.thread.join(timeout_s)
        if self.error is not None:
            raise self.error
