"""The Dask runner of the studies: a LocalCluster (or an existing scheduler) and progress lines.

``dask_client(workers, scheduler)`` yields a Client of a LocalCluster of ``workers`` processes
(one thread each, everything on 127.0.0.1, no dashboard) or of an existing cluster;
``Progress`` prints runs done/total, throughput and ETA; TaskError is a failed task (one
line naming it). Campaigns (dps_studies.campaign) and DP capability Level 3
(dps_studies.dnv_level3) run their tasks through it.
"""
import contextlib
import logging
import math
import time

from distributed import Client, LocalCluster

__all__ = ["ClusterError", "TaskError", "Progress", "dask_client", "clock"]


class ClusterError(ValueError):
    """A scheduler that cannot be reached (message: one line naming its address)."""


class TaskError(RuntimeError):
    """A task that failed on a worker (message: one line naming the task)."""


class Progress:
    """Runs done/total, throughput and ETA lines on stdout (``name``: the line's prefix)."""

    def __init__(self, total, done, name, every_s=2.0, unit="runs"):
        self.total, self.done, self.start_done = total, done, done
        self.name, self.unit = name, unit
        self.t0 = time.monotonic()
        self.every_s, self.last = every_s, -math.inf

    def add(self, n, force=False):
        """Count n finished runs; print a line at most every every_s seconds (or when forced)."""
        self.done += n
        now = time.monotonic()
        if not force and now - self.last < self.every_s and self.done < self.total:
            return
        self.last = now
        wall = now - self.t0
        new = self.done - self.start_done
        rate = 60.0 * new / wall if wall > 0 else float("nan")
        left = self.total - self.done
        eta = left * wall / new if new else float("nan")
        print(f"{self.name}: {self.done}/{self.total} {self.unit} "
              f"({100.0 * self.done / self.total:.0f} %), {rate:.1f} {self.unit}/min, "
              f"ETA {clock(eta)}", flush=True)


def clock(seconds):
    """Format a duration in s as 1h02m or 3m04s ("-" when not finite)."""
    if not math.isfinite(seconds):
        return "-"
    s = int(round(seconds))
    return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


@contextlib.contextmanager
def dask_client(workers=2, scheduler=None):
    """Yield a Dask Client: a LocalCluster of ``workers`` processes, or ``scheduler``'s.

    The LocalCluster (one thread per worker process, everything on 127.0.0.1, no dashboard)
    is closed on exit; an existing cluster (``scheduler`` ADDRESS) keeps running.
    """
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, ValueError, TypeError) as exc:
            raise ClusterError(f"--scheduler '{scheduler}': cannot connect "
                                f"({' '.join(str(exc).split())})") from None
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

