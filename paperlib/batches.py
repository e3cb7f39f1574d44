"""Large batches: chunks sized from a memory budget, worker processes, a progress bar.

A what-if sweep of a million closed loops does not fit in memory as one batch,
takes minutes on one core, and should say how far it has got. The runners of
the package (:func:`paperlib.orientation.simulate_cases`, the robot fleet, the
Monte Carlo studies) share three small tools for that:

* :func:`chunk_sizes` cuts ``n`` items into chunks whose working memory, over
  all the processes at work, stays within a budget (:data:`MEMORY_BUDGET`);
* :func:`run_chunks` runs a function on each chunk, in this process or in
  worker processes (``concurrent.futures`` with the ``spawn`` start method:
  forking a running Jupyter kernel is unsafe and warns on Python 3.12+), and
  returns the results in the order of the chunks;
* :func:`progress` is a ``tqdm.auto`` bar (a widget in JupyterLab, text in a
  terminal) for work expected to take more than :data:`PROGRESS_AFTER_S`,
  and nothing where outputs are kept or compared: the environment variable
  ``PAPERLIB_PROGRESS=0`` (set by the Makefile for the tests, nbval and the
  notebook runs) turns every bar off, ``PAPERLIB_PROGRESS=1`` forces them on.

Written here rather than taken from joblib: the package needs only an ordered
map over chunks with a spawn context and a bounded number of chunks in flight,
which ``concurrent.futures`` gives; joblib's memory mapping and caching are not
needed.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

__all__ = ["MEMORY_BUDGET", "PARALLEL_AFTER_S", "PROGRESS_AFTER_S", "available_cores",
           "available_memory", "check_workers", "chunk_sizes", "default_workers", "progress",
           "progress_enabled", "run_chunks", "SizedIterable"]

#: Default working-memory budget of a chunked batch [bytes], the total over the
#: parent process and its workers (128 MiB, about 134 MB).
MEMORY_BUDGET = 128 * 2 ** 20

#: Work expected to take longer than this [s] shows a progress bar (unless turned off).
PROGRESS_AFTER_S = 5.0

#: One worker process pays for itself above this much expected work [s]: starting
#: one (a fresh interpreter importing numpy, pandas and the package) takes about 1-2 s.
PARALLEL_AFTER_S = 15.0


class SizedIterable:
    """Items made one at a time by a function, with their number known in advance.

    Lets a long loop over lazily made items (e.g. Monte Carlo records) show how
    far it has got without holding every item.

    Parameters
    ----------
    make : callable
        Returns a fresh iterator over the items at each call.
    length : int
        How many items it yields.
    """

    def __init__(self, make: Callable[[], Iterable[Any]], length: int):
        self._make, self._length = make, int(length)

    def __iter__(self):
        return iter(self._make())

    def __len__(self) -> int:
        return self._length


def available_cores() -> int:
    """The CPU cores this process may run on (at least 1).

    Returns
    -------
    int
        ``os.process_cpu_count()`` where Python has it (3.13), else the
        scheduler's affinity set, else ``os.cpu_count()``.
    """
    counter = getattr(os, "process_cpu_count", None)
    if counter is not None:
        return max(1, counter() or 1)
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def available_memory() -> float:
    """Memory the machine can give a process now [bytes].

    Returns
    -------
    float
        ``MemAvailable`` of ``/proc/meminfo`` on Linux, else the free physical
        pages (``os.sysconf``), else infinity when neither is known.
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def default_workers(expected_seconds: float) -> int:
    """Worker processes for work of a given expected length on one core.

    Parameters
    ----------
    expected_seconds : float
        Estimated run time in one process [s].

    Returns
    -------
    int
        Every available core when the work is long enough to pay for starting
        the workers (:data:`PARALLEL_AFTER_S`), else 1 (run in this process).
    """
    return available_cores() if expected_seconds >= PARALLEL_AFTER_S else 1


def check_workers(workers: int | None, expected_seconds: float) -> int:
    """``workers`` checked, or its default for the expected work.

    Parameters
    ----------
    workers : int or None
        Worker processes asked for (1: this process only); None for
        :func:`default_workers`.
    expected_seconds : float
        Estimated run time in one process [s].

    Returns
    -------
    int
        At least 1.
    """
    if workers is None:
        return default_workers(expected_seconds)
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1 (1: no worker processes), "
                         f"got {workers!r}.")
    return int(workers)


def chunk_sizes(n_items: int, bytes_per_item: float, memory_budget: float = MEMORY_BUDGET,
                workers: int = 1, min_chunk: int = 2) -> list[int]:
    """Cut ``n_items`` into chunks that keep the working memory within a budget.

    Parameters
    ----------
    n_items : int
        Items to run (e.g. closed-loop cases).
    bytes_per_item : float
        Working memory of one item while its chunk runs [bytes].
    memory_budget : float
        Total over the ``workers`` processes that run chunks at the same time
        [bytes] (default :data:`MEMORY_BUDGET`).
    workers : int
        Processes running one chunk each at a time.
    min_chunk : int
        Smallest chunk; a remainder smaller than this joins the chunk before it
        (numpy sums a single column in another order than a block of columns,
        so a chunk of one case would not give the same bits as a batch).

    Returns
    -------
    list of int
        Chunk lengths, summing to ``n_items``, all but the last equal.
    """
    if n_items < 0 or int(n_items) != n_items:
        raise ValueError(f"n_items must be a whole number >= 0, got {n_items!r}.")
    if not (memory_budget > 0 and bytes_per_item > 0):
        raise ValueError(f"memory_budget ({memory_budget!r} bytes) and bytes_per_item "
                         f"({bytes_per_item!r}) must be positive; give a budget in bytes, "
                         "e.g. 512 * 2**20.")
    if n_items == 0:
        return []
    per_chunk = max(int(min_chunk), int(memory_budget // (max(1, workers) * bytes_per_item)))
    sizes = [per_chunk] * (n_items // per_chunk)
    rest = n_items - per_chunk * len(sizes)
    if rest:
        if sizes and rest < min_chunk:
            sizes[-1] += rest
        else:
            sizes.append(rest)
    return sizes


def progress_enabled(expected_seconds: float, progress: bool | None = None) -> bool:
    """Whether to show a progress bar.

    Parameters
    ----------
    expected_seconds : float
        Estimated run time [s].
    progress : bool or None
        The caller's choice; None: decide from the environment variable
        ``PAPERLIB_PROGRESS`` (``0``/``off``/``false``/``no``: never; ``1``/``on``/
        ``true``/``yes``: always) and otherwise from the expected time
        (:data:`PROGRESS_AFTER_S`).

    Returns
    -------
    bool
    """
    if progress is not None:
        return bool(progress)
    setting = os.environ.get("PAPERLIB_PROGRESS", "").strip().lower()
    if setting in ("0", "off", "false", "no"):
        return False
    if setting in ("1", "on", "true", "yes"):
        return True
    return expected_seconds > PROGRESS_AFTER_S


class _NoBar:
    """What :func:`progress` returns when no bar is shown: ``update`` and ``close`` do nothing."""

    def update(self, n: int = 1) -> None:
        """Nothing (the interface of a tqdm bar)."""

    def close(self) -> None:
        """Nothing (the interface of a tqdm bar)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class _LazyBar:
    """A bar that decides after its first update whether the work is long enough to show."""

    def __init__(self, total, desc, unit, show):
        self._args, self._show = (total, desc, unit), show
        self._start, self._done, self._bar = time.perf_counter(), 0, None

    def update(self, n: int = 1) -> None:
        """Count ``n`` steps; on the first call, estimate the whole and maybe open the bar."""
        self._done += n
        if self._bar is None:
            total, desc, unit = self._args
            elapsed = time.perf_counter() - self._start
            expected = elapsed / self._done * (total if total else self._done)
            self._bar = _open_bar(total, desc, unit, expected, self._show)
            self._bar.update(self._done)
        else:
            self._bar.update(n)

    def close(self) -> None:
        """Close the bar, if one was opened."""
        if self._bar is not None:
            self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _open_bar(total, desc, unit, expected_seconds, show):
    """A tqdm.auto bar, or a stand-in, as :func:`progress_enabled` decides."""
    if not progress_enabled(expected_seconds, show):
        return _NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:                  # tqdm is a dependency; without it, no bar
        return _NoBar()
    shell = _kernel_shell()
    if shell is None:               # a terminal: tqdm's text bar
        return tqdm(total=total, desc=desc, unit=unit, leave=False)
    if _cell_has_output(shell):     # a bar could not be taken out again without the rest
        return _NoBar()
    return _CellBar(shell, tqdm(total=total, desc=desc, unit=unit, leave=False))


# A notebook bar is a widget in the cell's output; closed, it would stay there (an output
# with a random widget id that JupyterLab saves, so a run dirties the notebook). A bar is
# therefore shown only as the first output of its cell and, when it closes, the cell's
# outputs are cleared if the bar is still all of them, which leaves the cell as a run
# without a bar leaves it. The outputs of each cell are counted from the import on, in a
# Jupyter kernel: displays by a hook on the kernel's display publisher, printed text by
# wrapping the writes of sys.stdout and sys.stderr at the start of each cell (as
# IPython's own record of a cell's outputs does, which it undoes when the cell ends).
_outputs = {"displays": 0, "text": 0}


def _kernel_shell():
    """The running Jupyter kernel's shell, or None (a terminal, a script, no IPython)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if shell is None or type(shell).__name__ != "ZMQInteractiveShell":
        return None
    return shell if _install_counters(shell) else None


def _counted(write):
    def counted_write(text, *args, **kwargs):
        if text:
            _outputs["text"] += 1
        return write(text, *args, **kwargs)
    counted_write.paperlib_counted = True
    return counted_write


def _new_cell(*_):
    """At the start of a cell: no output yet; count what it prints."""
    _outputs.update(displays=0, text=0)
    for stream in (sys.stdout, sys.stderr):
        if not getattr(stream.write, "paperlib_counted", False):
            stream.write = _counted(stream.write)


def _install_counters(shell) -> bool:
    """Count the outputs of each cell (once per shell); False if the kernel cannot."""
    pub = getattr(shell, "display_pub", None)
    if getattr(pub, "_paperlib_counted", False):
        return True
    if not hasattr(pub, "register_hook") or not hasattr(shell, "events"):
        return False

    def hook(msg):
        if msg.get("header", {}).get("msg_type") == "display_data":
            _outputs["displays"] += 1
        return msg

    pub.register_hook(hook)
    shell.events.register("pre_run_cell", _new_cell)
    for stream in (sys.stdout, sys.stderr):   # the cell running now
        if not getattr(stream.write, "paperlib_counted", False):
            stream.write = _counted(stream.write)
    pub._paperlib_counted = True
    return True


def _cell_outputs(shell) -> tuple[int, int]:
    """Displays and printed texts of the running cell so far."""
    sys.stdout.flush()
    sys.stderr.flush()
    return _outputs["displays"], _outputs["text"]


def _cell_has_output(shell) -> bool:
    return _cell_outputs(shell) != (0, 0)


class _CellBar:
    """A tqdm notebook bar that takes itself out of the cell's output when it closes."""

    def __init__(self, shell, bar):
        self._shell, self._bar = shell, bar
        self._displays = _cell_outputs(shell)[0]     # the bar's own display

    def update(self, n: int = 1) -> None:
        """Count ``n`` steps (as tqdm)."""
        self._bar.update(n)

    def close(self) -> None:
        """Close the bar and clear the cell's output, if the bar is still all of it."""
        if self._bar is None:
            return
        self._bar.close()
        self._bar = None
        if _cell_outputs(self._shell) == (self._displays, 0):
            from IPython.display import clear_output
            clear_output()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


_kernel_shell()       # in a Jupyter kernel: count displays from the import on


def progress(total: int | None, desc: str, expected_seconds: float | None = None,
             unit: str = "it", show: bool | None = None) -> Any:
    """A progress bar for ``total`` steps, or an object that does nothing.

    Parameters
    ----------
    total : int or None
        Steps the work will take (``update`` is called with the steps done);
        None when unknown.
    desc : str
        Text in front of the bar.
    expected_seconds : float, optional
        Estimated run time [s]; see :func:`progress_enabled`. None: estimated
        at the first ``update`` from the time the first steps took.
    unit : str
        Name of a step (``"case"``, ``"sample"``, ...).
    show : bool or None
        Force the bar on or off; None decides as :func:`progress_enabled`.

    Returns
    -------
    tqdm.auto.tqdm or a stand-in
        Has ``update(n)`` and ``close()`` and works as a context manager.
    """
    if expected_seconds is None:
        if show is False or not progress_enabled(float("inf"), show):
            return _NoBar()
        return _LazyBar(total, desc, unit, show)
    return _open_bar(total, desc, unit, expected_seconds, show)


def run_chunks(func: Callable[..., Any], chunks: Iterable[tuple], n_chunks: int, *,
               workers: int = 1, bar: Any = None,
               steps: Sequence[int] | None = None) -> list[Any]:
    """``[func(*args) for args in chunks]``, in this process or in worker processes.

    Parameters
    ----------
    func : callable
        A module-level function (worker processes import it by name).
    chunks : iterable of tuple
        The arguments of each call; consumed lazily, so that only a few
        chunks exist at a time (two per worker).
    n_chunks : int
        How many chunks ``chunks`` yields.
    workers : int
        1: run here, one chunk after the other; more: that many ``spawn``
        worker processes.
    bar : progress bar, optional
        Updated by ``steps[i]`` when chunk ``i`` is done (:func:`progress`).
    steps : sequence of int, optional
        Steps each chunk counts on the bar (default 1 each).

    Returns
    -------
    list
        The results of the chunks, in their order.
    """
    steps = [1] * n_chunks if steps is None else list(steps)
    bar = _NoBar() if bar is None else bar
    if workers <= 1 or n_chunks <= 1:
        out = []
        for i, args in enumerate(chunks):
            out.append(func(*args))
            bar.update(steps[i])
        return out
    results: list[Any] = [None] * n_chunks
    iterator = enumerate(chunks)
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, n_chunks), mp_context=context) as pool:
        pending = {}
        for _ in range(2 * workers):                 # a bounded number of chunks in flight
            nxt = next(iterator, None)
            if nxt is None:
                break
            pending[pool.submit(func, *nxt[1])] = nxt[0]
        while pending:
            done = next(iter(wait(pending, return_when=FIRST_COMPLETED)[0]))
            index = pending.pop(done)
            results[index] = done.result()
            bar.update(steps[index])
            nxt = next(iterator, None)
            if nxt is not None:
                pending[pool.submit(func, *nxt[1])] = nxt[0]
    return results
