"""The progress bar observer (tqdm on stderr; appears only when a run lasts more than `delay` s)."""

from __future__ import annotations

from harness.master import Execution


class ProgressBar:
    """Observer: a tqdm bar over the base steps, updated at most every 1/1000 of the run."""

    def __init__(self, n_steps: int, delay: float = 1.0) -> None:
        self.n_steps = n_steps
        self.delay = delay
        self._bar = None
        self._stride = max(1, n_steps // 1000)
        self._done = 0

    def attach(self, execution: Execution) -> None:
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
