"""The Ray engine: each job (a mesh path and view numbers) is a Ray task on an existing cluster
(``address``), or on a local Ray instance when none is given and Ray is not running yet. Workers
write the files under the dataset folder themselves (a path every node can reach); the driver
gets the manifest rows back. Needs ``pip install 'persp[ray]'``."""

from __future__ import annotations

from typing import Any, Callable, Dict, Generator, List, Optional, Sequence, Tuple

from .job import Job

__all__ = ["run"]

Rows = List[Dict[str, Any]]


def _call(work: Callable[[Job], Rows], job: Job) -> Rows:
    """The task body (Ray takes plain functions; ``work`` is a picklable partial)."""
    return work(job)


def run(jobs: Sequence[Job], work: Callable[[Job], Rows], address: Optional[str] = None) -> Generator[Tuple[Job, Rows], None, None]:
    """Yields each job with its rows as its task finishes; stopping early cancels the tasks
    left. Ray is started here (and stopped after) only if it is not initialized already."""
    try:
        import ray
    except ImportError:
        raise ImportError("engine='ray' needs Ray: pip install 'persp[ray]'") from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1)(_call)
    refs = {task.remote(work, j): j for j in jobs}
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                yield refs[r], ray.get(r)
    finally:
        for r in pending:
            ray.cancel(r)
        if started:
            ray.shutdown()
