"""The progress of :func:`liegeo.register`: a tqdm bar on a terminal or in a notebook, one
plain line per run elsewhere.
"""

from __future__ import annotations

import sys

from liegeo._notebook_env import redraws_in_place
from liegeo.history import IterationRecord
from liegeo.registration.result import Run


class _Progress:
    """Progress of :func:`register`: a tqdm bar on a terminal or in a notebook,
    one plain line per run elsewhere (a log file or a pipe gets no bar redraws)."""

    def __init__(self, enabled: bool, desc: str, stream=None):
        self.desc, self.bar, self.lines = desc, None, None
        if not enabled:
            return
        stream = sys.stderr if stream is None else stream
        if redraws_in_place(stream):
            from tqdm.auto import tqdm

            self.bar = tqdm(desc=desc, unit="it", leave=True, file=stream)
        else:
            self.lines = stream

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()

    def callback(self, name: str, factor: int):
        """The per-iteration callback of a run (None without a bar)."""
        if self.bar is None:
            return None
        bar = self.bar

        def callback(record: IterationRecord) -> None:
            bar.update(1)
            bar.set_postfix_str(_postfix(name, factor, record), refresh=False)

        return callback

    def replay(self, run: Run) -> None:
        """Show a finished run that ran without this progress (its iterations, its line)."""
        if self.bar is not None and run.result.history:
            self.bar.set_postfix_str(_postfix(run.group, run.factor, run.result.history[-1]),
                                     refresh=False)
            self.bar.update(run.nit)
        self.run_done(run)

    def run_done(self, run: Run) -> None:
        """One line for the finished run when there is no bar."""
        if self.lines is None:
            return
        res = run.result
        self.lines.write(f"{self.desc}: {run.group} /{run.factor}: {run.nit} it, "
                         f"{res.nfev} evaluations, sampled MI {-res.fun:.4f}, "
                         f"diam {res.history[-1].diameter if res.history else 0.0:.2e}, "
                         f"{run.seconds:.1f} s, {res.message.split(':')[0]}\n")
        self.lines.flush()


def _postfix(name: str, factor: int, record: IterationRecord) -> str:
    # "sampled": the level's own objective on its samples, not the CLI summary's estimate
    return (f"{name} /{factor} it {record.iteration} sampled MI {-record.fvals[0]:.4f} "
            f"diam {record.diameter:.2e}")
