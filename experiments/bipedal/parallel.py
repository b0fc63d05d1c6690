"""Run independent experiment units (pretraining, policies) in spawned worker processes.

A failed unit is reported the moment it fails and the others go on; at the end the failures are raised
together (finished units keep their outputs, so rerunning the command retries only what failed).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import Any

__all__ = ["run_units"]


def run_units(fn: Callable[[Any], Any], jobs: Mapping[str, Any], workers: int, on_done: Callable[[str, Any], None],
              log: Callable[[str], None], what: str) -> None:
    """``fn(job)`` for every ``name -> job`` of ``jobs`` in ``workers`` spawned processes; ``on_done(name, result)``
    as each finishes (also after a failure, with ``result`` None). ``what`` names the units in messages.

    Raises:
        RuntimeError: One or more units failed (all of them are listed).
    """
    failed: dict[str, str] = {}
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(fn, job): name for name, job in jobs.items()}
        for fut in as_completed(futures):
            name = futures[fut]
            try:
                result = fut.result()
            except Exception as err:  # one unit's failure must not hide behind the others' hours of work
                failed[name] = f"{type(err).__name__}: {err}"
                log(f"[{what}] {name}: FAILED ({failed[name]}); the other units go on")
                result = None
            on_done(name, result)
    if failed:
        raise RuntimeError(f"{len(failed)} {what} unit(s) failed (rerun the command to retry them; finished units "
                           "are kept): " + "; ".join(f"{u}: {e}" for u, e in failed.items()))
