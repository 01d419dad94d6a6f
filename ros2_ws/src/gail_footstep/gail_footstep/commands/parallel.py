"""Episodes in parallel: in this process, on a pool of spawned processes (--jobs N), or as tasks on a
Ray cluster (--ray [ADDRESS]); the results come back in job order either way.

`init(init_args)` builds a process's episode runner once (a module global of the command), `work(job)`
runs one episode with it. Both are module-level functions of an installed module, so Ray sends them
by reference: every node of a cluster needs the same venv and workspace (README, "Run on a
cluster").

Ray: with no address a local instance starts with --jobs CPUs (and stops at the end); with
HOST:PORT (or "auto") the tasks go to that running cluster, one CPU each. The ROS domain of a
graph on Ray is chosen per job (ray_domain), since tasks share no pool worker numbering.
"""

from __future__ import annotations

LOCAL = "local"
"""--ray's value when given without an address: start a local instance."""


def add_ray_argument(parser) -> None:
    parser.add_argument("--ray", nargs="?", const=LOCAL, default=None, metavar="ADDRESS",
                        help="run the episodes as Ray tasks: on a local instance of --jobs CPUs, or on the cluster "
                             "at ADDRESS (HOST:PORT or auto; `ray start --head` there); records in --jobs order")


MAX_ROS_DOMAIN = 101
"""The largest ROS_DOMAIN_ID whose Fast DDS ports stay below the ephemeral range on Linux."""


def ros_domain_for_worker(base: int, worker: int, jobs: int) -> int:
    """The ROS domain of pool worker `worker` (1..jobs; 0: the parent) of a command whose own
    domain is `base`: base + worker, so that no two graphs of one command share a domain.
    ValueError when base + jobs passes MAX_ROS_DOMAIN or base is negative."""
    if base < 0 or base + jobs > MAX_ROS_DOMAIN:
        raise ValueError(f"ROS_DOMAIN_ID {base} + {jobs} workers passes {MAX_ROS_DOMAIN}: set a lower ROS_DOMAIN_ID")
    if not 0 <= worker <= jobs:
        raise ValueError(f"worker {worker}: expected 0..{jobs}")
    return base + worker


def ros_domain_base(jobs: int) -> int:
    """The domain that a command's pool workers count on from (ros_domain_for_worker): this
    process's ROS_DOMAIN_ID, or a free-looking one from its pid; ValueError when base + jobs passes
    MAX_ROS_DOMAIN."""
    import os

    base = int(os.environ.get("ROS_DOMAIN_ID", 1 + os.getpid() % 90))
    ros_domain_for_worker(base, jobs, jobs)
    return base


def pool_worker_domain(base: int, jobs: int) -> int:
    """In a pool worker of run_jobs (the k-th process the parent started, k counting on over
    pools), its ROS domain ros_domain_for_worker(base, (k - 1) % jobs + 1, jobs); in the parent
    base's own."""
    import multiprocessing

    identity = multiprocessing.current_process()._identity  # (k,) in the k-th worker, () in the parent
    worker = (identity[0] - 1) % jobs + 1 if identity else 0
    return ros_domain_for_worker(base, worker, jobs)


def ray_domain(job_index: int, base: int = 1, span: int = 100) -> int:
    """The ROS domain of job `job_index` on Ray: base + job_index mod span (two graphs of the same
    run share one only when span jobs or more run at once)."""
    return base + job_index % span


def _ray_call(init, init_args, work, job):
    key = (init.__module__, init.__qualname__, repr(init_args))
    if _RAY_STATE.get("key") != key:  # one runner per Ray worker process and command
        init(*init_args)
        _RAY_STATE["key"] = key
    return work(job)


_RAY_STATE: dict = {}


def run_jobs(jobs: list, init, init_args: tuple, work, n_jobs: int = 1, ray_address: str | None = None):
    """Yields work(job) for every job, in job order (module doc)."""
    if ray_address is not None:
        yield from _run_on_ray(jobs, init, init_args, work, n_jobs, ray_address)
        return
    if n_jobs == 1:
        init(*init_args)
        yield from map(work, jobs)
        return
    import multiprocessing

    # spawn: each worker imports and builds its own runner (no PyBullet client, DDS participant or
    # torch thread pool is shared with the parent); imap keeps the results in job order.
    pool = multiprocessing.get_context("spawn").Pool(n_jobs, initializer=init, initargs=init_args)
    try:
        yield from pool.imap(work, jobs)
    finally:
        pool.terminate()


def _run_on_ray(jobs, init, init_args, work, n_jobs, address):
    import ray

    started = not ray.is_initialized()
    if started:
        # A local instance's workers inherit this process's environment (the sourced workspace); a
        # cluster's nodes have theirs from the shell that ran `ray start` (README).
        if address == LOCAL:
            ray.init(num_cpus=n_jobs, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    task = ray.remote(num_cpus=1, max_retries=0)(_ray_call)
    try:
        futures = [task.remote(init, init_args, work, job) for job in jobs]
        for f in futures:
            yield ray.get(f)
    finally:
        if started:
            ray.shutdown()
