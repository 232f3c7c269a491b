"""Observers: what reads values during a run, never sets them (`harness.master.protocols.Observer`).

An observer is given a read-only view of the execution (`ObservedExecution`, made by
`harness.master.execution.ExecutionView`): it registers the variables it reads with `watch` in
`attach`, reads them through `watched_arrays` (read-only arrays updated in place) and is told
`sample(k, t_k)` at every communication point once its outputs are published, and `finish()` at
the end. The observers of a run (`harness.run`), in the order they sample:

* `harness.guards.PlausibilityGuard`: stops a run whose state cannot be physical (first);
* `harness.recorder.Recorder`: writes the watched variables to the output file;
* `ProgressBar` (here): the tqdm bar on stderr.
"""

from __future__ import annotations

from harness.master.protocols import ObservedExecution

__all__ = ["ProgressBar"]


class ProgressBar:
    """Observer: a tqdm bar over the base steps, updated at most every 1/1000 of the run."""

    def __init__(self, n_steps: int, delay: float = 1.0) -> None:
        self.n_steps = n_steps
        self.delay = delay
        self._bar = None
        self._stride = max(1, n_steps // 1000)
        self._done = 0

    def attach(self, execution: ObservedExecution) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=self.n_steps,
            delay=self.delay,
            unit="step",
            mininterval=0.25,
            dynamic_ncols=True,
            leave=False,
        )

    def sample(self, k: int, t: float) -> None:
        if k % self._stride == 0 and k > self._done:
            self._bar.update(k - self._done)
            self._done = k

    def finish(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
