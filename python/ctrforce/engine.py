"""Where many independent simulate -> estimate tasks run: in this process, on a local Dask
cluster, or on a user's ``dask.distributed`` scheduler (``ctrforce study``, ``python -m
ctrforce.report --workers N``).

A task is a picklable top-level function applied to a plain-data item (robot TOML text, numbers,
lists); it returns plain data. The engine returns the outcomes in the order of the items,
whatever order the workers finish in, so results do not depend on the number of workers. A task
that raises is an outcome too (``Outcome.error``), never a lost item and never the end of the
run; so is a worker that dies under a task.

Local clusters use processes with one thread each: the C++ core releases the GIL, but a
process holds its own solver state, and processes keep one task's crash from taking the others.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import traceback


@dataclasses.dataclass
class Outcome:
    """What one task gave: ``value`` (its return value) or ``error`` (one line: type and message)."""

    value: object = None
    error: str = ""

    @property
    def ok(self):
        return not self.error


def guarded(fn, item):
    """fn(item), with an exception turned into an Outcome carrying its one-line text."""
    try:
        return Outcome(value=fn(item))
    except Exception as e:  # noqa: BLE001 -- recorded in the results, by design
        text = " ".join(str(e).split()) or traceback.format_exception_only(type(e), e)[-1].strip()
        return Outcome(error=f"{type(e).__name__}: {text}")


class EngineError(RuntimeError):
    """The engine could not start (bad scheduler address, no Dask installed, ...)."""


class Engine:
    """``Engine(workers=0)``: serial, in this process. ``Engine(workers=N)``: a local Dask
    cluster of N single-threaded worker processes (N = None: one per CPU). ``Engine(scheduler=
    "tcp://host:8786")``: an existing cluster (its workers need ctrforce installed).
    ``Engine(client=c)``: a ``distributed.Client`` the caller owns. Use as a context manager."""

    def __init__(self, workers=None, scheduler=None, client=None, progress=False, label="tasks"):
        if workers is not None and workers < 0:
            raise EngineError(f"--workers {workers}: must be >= 0 (0: serial, in this process)")
        self.workers, self.scheduler, self.client = workers, scheduler, client
        self.progress, self.label = progress, label
        self._own, self._cluster = False, None

    @property
    def serial(self):
        return self.client is None and self.scheduler is None and self.workers == 0

    def describe(self):
        """One line: where the tasks run."""
        if self.serial:
            return "serial (this process)"
        if self.scheduler:
            return f"Dask scheduler {self.scheduler}"
        n = len(self.client.scheduler_info().get("workers", {})) if self.client is not None else self.workers
        return f"Dask, {n} worker process(es)"

    def __enter__(self):
        if self.serial or self.client is not None:
            return self
        try:
            import logging

            from distributed import Client, LocalCluster
        except ImportError as e:
            raise ImportError(name="distributed", msg=str(e)) from e
        try:
            if self.scheduler:
                self.client = Client(self.scheduler, timeout="10s")
            else:
                n = self.workers or os.cpu_count() or 1
                self._cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
                self.client = Client(self._cluster)
        except (OSError, TimeoutError, ValueError) as e:
            where = self.scheduler or "a local cluster"
            raise EngineError(f"cannot start Dask on {where}: {' '.join(str(e).split())}") from None
        self._own = True
        return self

    def __exit__(self, *exc):
        if self._own:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()
            self.client, self._cluster, self._own = None, None, False
        return False

    def map(self, fn, items):
        """[Outcome] of fn over items, in the order of items."""
        items = list(items)
        bar = _bar(len(items), self.label, self.progress)
        try:
            if self.serial:
                out = []
                for item in items:
                    out.append(guarded(fn, item))
                    bar.update(1)
                return out
            return self._map_dask(fn, items, bar)
        finally:
            bar.close()

    def _map_dask(self, fn, items, bar):
        from distributed import as_completed

        out = [None] * len(items)
        pending = list(range(len(items)))
        # A worker that dies takes the tasks queued on it along: those lost with it get a second
        # run once the rest is done, so only the task that kills its worker is an error.
        for last in (False, True):
            futures = self.client.map(guarded, [fn] * len(pending), [items[k] for k in pending], pure=False)
            index = {f.key: k for k, f in zip(pending, futures)}
            lost = []
            for f in as_completed(futures):
                k = index[f.key]
                try:
                    out[k] = f.result()
                except Exception as e:  # noqa: BLE001 -- the worker died under this task (KilledWorker, ...)
                    if not last:
                        lost.append(k)
                        f.release()
                        continue
                    out[k] = Outcome(error=f"{type(e).__name__}: {' '.join(str(e).split())}")
                f.release()
                bar.update(1)
            if not lost:
                break
            pending = sorted(lost)
        return out


def _bar(total, label, enabled):
    """A tqdm progress bar on stderr (a no-op without tqdm or when disabled)."""
    if enabled:
        try:
            from tqdm import tqdm

            return tqdm(total=total, desc=label, file=sys.stderr, unit="task", dynamic_ncols=True)
        except ImportError:
            pass
    return _NoBar()


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass
