"""The local engine: a pool of worker threads on this machine (the renders release the GIL),
one job (mesh) at a time per worker, each render single-threaded so the pool fills the cores."""

from __future__ import annotations

import os
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from typing import Any, Callable, Dict, Generator, List, Optional, Sequence, Tuple

from .job import Job

__all__ = ["run"]

Rows = List[Dict[str, Any]]


def run(jobs: Sequence[Job], work: Callable[[Job], Rows], workers: Optional[int] = None) -> Generator[Tuple[Job, Rows], None, None]:
    """Yields each job with its rows as it finishes. Stopping early (an exception in the
    consumer, Ctrl-C) cancels the jobs not started and waits for those running, whose files are
    then complete."""
    pool = ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    try:
        pending = {pool.submit(work, j): j for j in jobs}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield pending.pop(f), f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
