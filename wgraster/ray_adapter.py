"""Ray as a ``concurrent.futures.Executor``: a pool of actors, each a long-lived process that
keeps what the functions it runs keep (``render_many``'s workers: one Renderer and their
recent scenes). Needs ``pip install wgraster[ray]``."""

from __future__ import annotations

import concurrent.futures as cf
import threading
from collections import deque
from collections.abc import Callable
from typing import Any


class _Actor:
    """Runs the functions it is sent, one at a time, in its own process."""

    def call(self, fn: Callable, args: tuple, kwargs: dict) -> Any:
        return fn(*args, **kwargs)


class RayExecutor(cf.Executor):
    """Submits each call to an idle actor of a pool of ``num_actors`` (default: as many as
    the cluster's CPUs, or GPUs when ``num_gpus`` > 0, allow), queueing calls while all are
    busy. ``num_cpus`` / ``num_gpus``: the resources each actor holds (``num_gpus=1`` puts
    one actor on each GPU). Connects with ``ray.init(address)`` unless Ray is initialised
    already (``address=None``: a local instance, or the cluster ``RAY_ADDRESS`` names).
    ``shutdown()`` ends the actors, not the Ray instance."""

    def __init__(self, num_actors: int | None = None, *, num_cpus: float = 1, num_gpus: float = 0,
                 address: str | None = None) -> None:
        import ray

        if not ray.is_initialized():
            ray.init(address=address)
        resources = ray.cluster_resources()
        if num_actors is None:
            per = [(resources.get("CPU", 1), num_cpus)] + ([(resources.get("GPU", 0), num_gpus)] if num_gpus else [])
            num_actors = max(1, int(min(have // need for have, need in per if need)))
        if num_actors < 1:
            raise ValueError(f"num_actors must be at least 1, got {num_actors}")
        actor = ray.remote(num_cpus=num_cpus, num_gpus=num_gpus)(_Actor)
        self._ray = ray
        self._actors = [actor.remote() for _ in range(num_actors)]
        self._idle = deque(self._actors)
        self._queue: deque[tuple[Callable, tuple, dict, cf.Future]] = deque()
        self._busy = 0
        self._lock = threading.Lock()
        self._all_idle = threading.Condition(self._lock)
        self._shutdown = False

    @property
    def num_actors(self) -> int:
        return len(self._actors)

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> cf.Future:
        future: cf.Future = cf.Future()
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit to a RayExecutor after shutdown()")
            self._queue.append((fn, args, kwargs, future))
            self._dispatch()
        return future

    def _dispatch(self) -> None:
        """Start queued calls on idle actors (with the lock held)."""
        while self._idle and self._queue:
            fn, args, kwargs, future = self._queue.popleft()
            if not future.set_running_or_notify_cancel():
                continue
            actor = self._idle.popleft()
            self._busy += 1
            ref = actor.call.remote(fn, args, kwargs)
            ref.future().add_done_callback(lambda done, a=actor, f=future: self._finished(a, f, done))

    def _finished(self, actor: Any, future: cf.Future, done: cf.Future) -> None:
        try:
            future.set_result(done.result())
        except BaseException as exc:   # the remote error (or the actor's death), for the caller
            future.set_exception(exc)
        with self._lock:
            self._busy -= 1
            self._idle.append(actor)
            self._dispatch()
            self._all_idle.notify_all()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._shutdown = True
            if cancel_futures:
                while self._queue:
                    self._queue.popleft()[3].cancel()
            if wait:
                self._all_idle.wait_for(lambda: not self._queue and self._busy == 0)
        for actor in self._actors:
            self._ray.kill(actor)
