"""Where a sweep's units run: worker processes on this machine, or Ray tasks on a cluster.

Both train a unit (a run of one seed) with ``rrcc.runs.train.train_seed(options, seed,
resume=True)`` on the unit's own run folder, so a unit that was interrupted (Ctrl-C,
SIGTERM, a killed worker) continues from its last checkpoint when it runs again, and
the same seed gives the same bytes whichever executor ran it. An executor's ``run(units,
report)`` runs the units, passes every report (``{"unit": folder, "event": "start" |
"progress" | "end", ...}``, ``rrcc.runs.pool.unit_report``) to ``report`` in the calling
thread, and stops cleanly on SIGINT or SIGTERM: running units checkpoint after the
decision in progress and return, units not started are not started.

On this machine the units run in ``rrcc train``'s own pool (``rrcc.runs.pool.Pool``).
Ray (an optional extra, ``pip install "rrcc[ray]"``) is imported here only, when asked
for. Its units are Ray core tasks with ``max_retries``: a task whose worker process dies
is run again by Ray, and resumes from the unit's checkpoint. A cluster's
nodes must see the sweep's folder (and any task file) at the same path.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from rrcc.runs import train
from rrcc.runs.options import RunOptions
from rrcc.runs.pool import Pool, Stop, check_workers, unit_report

Report = Callable[[dict], None]


# --- this machine's cores -------------------------------------------------------


class LocalPool:
    """Units in ``workers`` processes of this machine (default: one per core; with one, in
    this process): ``rrcc train``'s pool. A unit whose worker dies or fails is named once
    the others have ended (``RunError``); running the sweep again continues it."""

    def __init__(self, workers: int | None = None):
        self.pool = Pool(workers, again="run the sweep again to continue it")

    def run(self, units: list[RunOptions], report: Report) -> None:
        self.pool.run([(u, u.seeds[0]) for u in units], train.train_seed, resume=True, report=report)


# --- Ray ----------------------------------------------------------------------


class RayCluster:
    """Units as Ray core tasks on the cluster at ``address`` (``"local"``: start one in this
    process with ``cpus`` CPUs, default all). A task whose worker dies is retried up to
    ``retries`` times, each retry resuming from the unit's checkpoint. If Ray is already
    initialised in this process, its cluster is used as it is."""

    def __init__(self, address: str, *, retries: int = 3, cpus: int | None = None):
        check_workers(cpus)  # the --workers of a cluster started here
        if retries < 0:
            raise ValueError(f"option --retries: expected an integer >= 0, found {retries}")
        self.address, self.retries, self.cpus = address, retries, cpus

    def run(self, units: list[RunOptions], report: Report) -> None:
        ray = _import_ray()
        from ray.util.queue import Queue

        started_here = not ray.is_initialized()
        if started_here:
            if self.address == "local":
                ray.init(address="local", num_cpus=self.cpus, include_dashboard=False)
            else:
                ray.init(address=self.address)
        try:
            reports = Queue(actor_options={"num_cpus": 0})
            task = ray.remote(num_cpus=1, max_retries=self.retries, retry_exceptions=False)(_ray_unit)
            refs = {task.remote(u, reports): u for u in units}
            _follow(ray, refs, reports, report)
        finally:
            if started_here:
                ray.shutdown()


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ValueError(
            'option --ray: Ray is not installed; install it with pip install "rrcc[ray]" '
            '(or pip install "ray[default]>=2.9")'
        ) from None
    return ray


def _ray_unit(options: RunOptions, reports) -> dict:
    """One unit in a Ray task: trained to its budget, resuming from its checkpoint (Ray's
    cancel interrupts the task as a SIGINT does, and ``train_seed``'s Stop turns that into
    a checkpoint and a return); its result record, or its ``interrupted`` record. Reports
    carry the unit's folder and this process's id."""
    (seed,) = options.seeds
    reports.put(unit_report(options, "start", seed=seed, pid=os.getpid()))

    def progress(record: dict) -> None:
        reports.put(unit_report(options, "progress", **record, pid=os.getpid()))

    return train.train_seed(options, seed, resume=True, progress=progress)


def _follow(ray, refs: dict, reports, report: Report) -> None:
    """Pass on the tasks' reports until every task has ended; on SIGINT/SIGTERM cancel the
    rest: Ray interrupts a running task's main thread, which ``train_seed`` turns into a
    checkpoint and a clean return. A unit that failed lets the others go on to their
    ends, as in the local pool; then its exception is raised."""
    pending = list(refs)
    failed: list[BaseException] = []
    with Stop() as stop:
        cancelled = False
        while pending:
            ready, pending = ray.wait(pending, num_returns=len(pending), timeout=0.1)
            for message in reports.get_nowait_batch(reports.qsize()):
                report(message)
            for ref in ready:
                unit = refs[ref]
                stopped = _interrupted(ray, ref, failed)
                report(unit_report(unit, "end", seed=unit.seeds[0], interrupted=stopped))
            if stop.requested and not cancelled:
                cancelled = True
                for ref in pending:
                    ray.cancel(ref)
        for message in reports.get_nowait_batch(reports.qsize()):
            report(message)
    if failed:
        raise failed[0]


def _interrupted(ray, ref, failed: list[BaseException]) -> bool:
    try:
        return bool(ray.get(ref).get("interrupted"))
    except ray.exceptions.TaskCancelledError:
        return True
    except ray.exceptions.RayTaskError as err:  # the unit raised: its own exception, for the caller
        failed.append(err.as_instanceof_cause())
    except ray.exceptions.RayError as err:  # retries used up, the cluster gone
        failed.append(err)
    return True
