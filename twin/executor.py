"""Independent jobs behind one interface: the experiments hand `Job`s to an executor and get results back in
completion order. `LocalExecutor` runs them in this process or in a process pool; `RayExecutor` as Ray tasks on
a local Ray or a running cluster.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from pathlib import Path
from typing import Callable, Iterable, Iterator, Protocol, TypeVar

J = TypeVar("J")
R = TypeVar("R")


class Executor(Protocol):
    def map_unordered(self, fn: Callable[[J], R], jobs: Iterable[J]) -> Iterator[tuple[J, R]]:
        """Run fn on every job; yield (job, result) as each finishes."""


class LocalExecutor:
    """`jobs` = 1 runs serially in this process (deterministic, debuggable); more uses a process pool."""

    def __init__(self, jobs: int = 1):
        self.jobs = max(1, int(jobs))

    def map_unordered(self, fn, jobs):
        jobs = list(jobs)
        if self.jobs == 1:
            for job in jobs:
                yield job, fn(job)
            return
        # forkserver: no fork of a multi-threaded parent (BLAS, tqdm); workers import what a job needs
        ctx = multiprocessing.get_context("forkserver")
        with cf.ProcessPoolExecutor(max_workers=self.jobs, mp_context=ctx) as pool:
            futures = {pool.submit(fn, job): job for job in jobs}
            for fut in cf.as_completed(futures):
                yield futures[fut], fut.result()


# The repository (twin's code, models/ and scenarios/) as Ray ships it to every worker, without what is local.
ROOT = Path(__file__).resolve().parents[1]
NOT_SHIPPED = [".venv", ".git", "runs", "**/__pycache__", "*.bt", "*.egg-info", "docs/img"]


def call(fn, job):
    """fn(job) as one Ray task (Ray's decorator takes functions, not the partials a sweep hands it)."""
    return fn(job)


class RayExecutor:
    """Jobs as Ray tasks of one CPU each. `address` None starts a local Ray with `jobs` CPUs (all of them if
    None) and stops it after the sweep; an address ("auto", "HOST:6379", "ray://HOST:10001") joins a running
    cluster, with its token where the cluster asks for one (Ray's RAY_AUTH_TOKEN or ~/.ray/auth_token).

    Nothing relies on a shared disk: Ray's runtime_env ships the repository (`working_dir`, without the venv,
    git and run folders) to every worker, and `ships_files` tells `experiments.run_jobs` to pack each job's
    scenario and model files into the job itself (`twin/shipping.py`)."""

    ships_files = True

    def __init__(self, address: str | None = None, jobs: int | None = None):
        self.address = address
        self.jobs = None if jobs is None else max(1, int(jobs))

    def map_unordered(self, fn, jobs):
        import ray
        jobs = list(jobs)
        if not jobs:
            return
        started = not ray.is_initialized()
        if started:
            try:  # "local": a new Ray of our own, even where `ray start` left a cluster for None to join
                ray.init(address=self.address or "local", num_cpus=self.jobs if self.address is None else None,
                         runtime_env={"working_dir": str(ROOT), "excludes": NOT_SHIPPED},
                         include_dashboard=False, log_to_driver=False, configure_logging=False)
            except ConnectionError as e:  # no cluster there, or its token (Ray's own text says where to put it)
                from .typed_yaml import ConfigError
                key, what = ("--address", self.address) if self.address else ("--executor", "ray")
                raise ConfigError(key, what, f"cannot join Ray: {e}") from None
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(call)
            pending = {task.remote(fn, job): job for job in jobs}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    yield pending.pop(ref), ray.get(ref)
        finally:
            if started:
                ray.shutdown()
