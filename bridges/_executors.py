"""Where the tasks of ensembles and block-wise segmentation run: in this process, a local
process pool or a dask cluster, and the loop that feeds them chains of dependent tasks.

Apart from :mod:`bridges.ensemble` so that segmentation can use them without importing the
simulation.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import sys
from collections.abc import Iterator

import numpy as np
from tqdm import tqdm  # the text bar: tqdm.auto warns in notebooks without ipywidgets

__all__ = ["SerialExecutor", "drive", "executor", "resolve"]


class SerialExecutor(cf.Executor):
    """Run each task in this process when it is submitted (no parallelism, no pickling).

    Examples
    --------
    >>> SerialExecutor().submit(pow, 2, 10).result()
    1024
    """

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as error:  # delivered through the future, as other executors do
            future.set_exception(error)
        return future


@contextlib.contextmanager
def executor(workers: int | None = None, scheduler: str | None = None,
             timeout: float = 10.0) -> Iterator[cf.Executor]:
    """An executor for :func:`bridges.ensemble.run`, :func:`bridges.ensemble.analyse` and
    block-wise segmentation, shut down on exit.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default: every core); ``1`` runs the tasks in this process.
        Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running ``dask scheduler`` (e.g. ``"tcp://10.0.0.1:8786"``): the tasks
        run on its workers. Needs the ``distributed`` extra.
    timeout : float
        Seconds to wait for the scheduler to answer.

    Yields
    ------
    concurrent.futures.Executor

    Raises
    ------
    ValueError
        For a bad worker count, when dask is missing or the scheduler cannot be reached.
    """
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("a dask scheduler needs dask.distributed: "
                             "pip install 'bridges[distributed]'") from None
        try:
            client = Client(scheduler, timeout=f"{float(timeout)}s")
        except (OSError, TimeoutError, ValueError) as error:
            raise ValueError(f"cannot reach the dask scheduler at {scheduler!r}: "
                             f"{str(error).splitlines()[0] if str(error) else error!r}") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if workers == 1:
        yield SerialExecutor()
        return
    pool = cf.ProcessPoolExecutor(max_workers=int(workers))
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def resolve(given) -> Iterator[cf.Executor]:
    if given is None:
        with executor() as pool:
            yield pool
    elif isinstance(given, cf.Executor):
        yield given
    else:
        raise TypeError(f"executor must be a concurrent.futures.Executor or None, "
                        f"got {type(given).__name__}")


def drive(pool: cf.Executor, chains: list, progress: bool, description: str) -> int:
    """Run chains of dependent tasks on ``pool``; returns the number of tasks computed.

    Each chain is an iterator protocol of its own: ``chain.next_task()`` gives
    ``(fn, args, label)`` or None when the chain is done, ``chain.done(result)`` records
    the result of the last task (and caches it). One task per chain is in flight at a time.
    On a failure, tasks not yet started are cancelled, the running ones are awaited (their
    results are kept) and a RuntimeError names the failed task.
    """
    pending: dict[cf.Future, tuple] = {}
    computed = 0
    total = sum(chain.remaining() for chain in chains)
    failure = None
    with tqdm(total=total, disable=not progress, unit="task", desc=description,
              smoothing=0.05, file=sys.stderr) as bar:
        # a serial executor computes at submission: one task at a time, so that each result
        # is cached before the next starts; other executors get one task per chain
        window = 1 if isinstance(pool, SerialExecutor) else len(chains)
        ready = list(chains)

        def fill():
            nonlocal failure
            while ready and len(pending) < window and failure is None:
                chain = ready.pop(0)
                task = chain.next_task()
                if task is not None:
                    fn, args, label = task
                    try:
                        pending[pool.submit(fn, *args)] = (chain, label)
                    except Exception as error:  # e.g. a pool broken by a killed worker
                        failure = (label, error)

        fill()
        while pending:
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for future in done:
                chain, label = pending.pop(future)
                if future.cancelled():
                    continue
                error = future.exception()
                if error is not None:
                    if failure is None:
                        failure = (label, error)
                        for other in pending:
                            other.cancel()
                    continue
                chain.done(future.result())
                computed += 1
                bar.update()
                ready.append(chain)
            fill()
    if failure is not None:
        label, error = failure
        raise RuntimeError(f"ensemble task {label} failed ({type(error).__name__}: {error}); "
                           f"finished tasks are cached, run again to resume") from error
    return computed
