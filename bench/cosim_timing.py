"""Where a co-simulation's wall time goes: timing proxies around the master's components and observers.

Nothing in harness/ is edited. `Timers.installed()` patches two methods of the master's public
`Execution` class (whatever module it lives in, found through `harness.master`):

* `__init__`: every slave handed to the master is wrapped in a `_Timed` proxy that times each
  method call (do_step, block reads/writes, gets/sets, whatever the FMI call path offers) into the
  bucket of the slave's FMU type (model name), and wraps the objects those methods return that come
  from harness (the value blocks) in proxies of the same bucket;
* `add_observer`: every observer (the CSV recorder, the plausibility guard) is wrapped the same way,
  into a bucket named after its class.

Only calls made through the objects the master holds are timed; what the master does between them
(value transfer, scheduling, the Python loop) is "master". If a hook is missing (the master was
reorganised), `installed()` raises `HookMissingError` with the reason; the caller reports it and runs
without the breakdown. The proxies' own cost per call is measured (`proxy_cost`) and subtracted.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager

RECORDER = "recorder"
_SLOTS = ("_target", "_bucket", "_timers")


class HookMissingError(RuntimeError):
    """The master no longer offers the surface the instrumentation patches."""


class _Timed:
    """Delegates everything to `_target`; method calls are timed into `_bucket`."""

    __slots__ = _SLOTS

    def __init__(self, target: object, bucket: str, timers: Timers) -> None:
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "_bucket", bucket)
        object.__setattr__(self, "_timers", timers)

    def __getattr__(self, attr: str):
        value = getattr(self._target, attr)
        if attr.startswith("__") or not callable(value) or isinstance(value, type):
            return value
        return self._timers.timed(value, self._bucket)

    def __setattr__(self, attr: str, value: object) -> None:
        setattr(self._target, attr, value)

    def __repr__(self) -> str:
        return f"<timed {self._target!r}>"


def _wrap_result(result: object, bucket: str, timers: Timers) -> object:
    """Objects of ours (value blocks) returned by a timed call are timed in the same bucket."""
    module = type(result).__module__ or ""
    if module.startswith("harness") and not isinstance(result, BaseException | type):
        return _Timed(result, bucket, timers)
    return result


def slave_type(slave: object) -> str:
    """FMU type of a master's slave: its model name (harness.fmu.FmuSlave.model.model_name)."""
    model = getattr(slave, "model", None)
    name = getattr(model, "model_name", None) or getattr(slave, "model_name", None)
    return str(name) if name else f"{type(slave).__name__} {getattr(slave, 'name', '?')}"


def observer_bucket(observer: object) -> str:
    cls = type(observer)
    if "recorder" in (cls.__module__ or "").lower() or "Recorder" in cls.__name__:
        return RECORDER
    return f"observer {cls.__name__}"


class Timers:
    """Seconds and call counts per bucket, accumulated while `installed()`."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.buckets_of: dict[str, str] = {}  # component name -> bucket

    def timed(self, method: Callable, bucket: str) -> Callable:
        seconds, calls, clock = self.seconds, self.calls, time.perf_counter

        def call(*args, **kwargs):
            t0 = clock()
            try:
                result = method(*args, **kwargs)
            finally:
                seconds[bucket] += clock() - t0
                calls[bucket] += 1
            return _wrap_result(result, bucket, self)

        return call

    def wrap_slave(self, slave: object) -> object:
        bucket = slave_type(slave)
        self.buckets_of[str(getattr(slave, "name", bucket))] = bucket
        return _Timed(slave, bucket, self)

    def wrap_observer(self, observer: object) -> object:
        return _Timed(observer, observer_bucket(observer), self)

    @contextmanager
    def installed(self) -> Iterator[Timers]:
        execution = _execution_class()
        init, add_observer = execution.__init__, getattr(execution, "add_observer", None)
        if add_observer is None:
            raise HookMissingError(f"{execution.__module__}.Execution has no add_observer")
        timers = self

        def timed_init(ex, slaves, *args, **kwargs):
            init(ex, [timers.wrap_slave(s) for s in slaves], *args, **kwargs)

        def timed_add_observer(ex, observer, *args, **kwargs):
            return add_observer(ex, timers.wrap_observer(observer), *args, **kwargs)

        execution.__init__ = timed_init
        execution.add_observer = timed_add_observer
        try:
            yield self
        finally:
            execution.__init__ = init
            execution.add_observer = add_observer


def _execution_class() -> type:
    try:
        from harness.master import Execution
    except ImportError as err:
        raise HookMissingError(f"harness.master.Execution is gone ({err})") from None
    if not isinstance(Execution, type):
        raise HookMissingError("harness.master.Execution is not a class")
    return Execution


def proxy_cost(n: int = 50_000) -> tuple[float, float]:
    """Seconds a proxied call adds per call, (inside, outside) the timed interval: `inside` is
    counted in the call's bucket, `outside` (the wrapper's call, bookkeeping after the clock stopped)
    lands in the master's rest. Both are subtracted. The master binds its per-step calls once
    (`harness.master.algorithms`: do_step, block reads and writes, observers' sample), so the
    proxied method is looked up once here too, as it calls it. Best of three."""

    class Probe:
        def f(self) -> None:
            pass

    plain = Probe()
    inside = outside = float("inf")
    for _ in range(3):
        timers = Timers()
        bare_f, proxied_f = plain.f, _Timed(plain, "probe", timers).f
        t0 = time.perf_counter()
        for _ in range(n):
            bare_f()
        bare = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(n):
            proxied_f()
        total = time.perf_counter() - t0 - bare
        measured = timers.seconds["probe"] - bare
        inside = min(inside, max(0.0, measured / n))
        outside = min(outside, max(0.0, (total - measured) / n))
    return inside, outside
