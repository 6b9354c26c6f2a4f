"""What ``python -m buv.report`` is asked for: ``ReportConfig`` (every field a command-line option)
and the figure formats, apart from the statistics and figures so that the command line (and its
``--help``) is built without importing them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from buv.report.runs import ReportError

__all__ = ["FORMATS", "ReportConfig"]

FORMATS = ("png", "pdf", "svg")


@dataclass
class ReportConfig:
    """``python -m buv.report`` (every field is a command-line option)."""

    threshold: float = 0.9  # evaluation score to reach for "frames to threshold"
    metric: str = "eval/success_rate"  # the metrics.csv column of the threshold, the profiles and P(improvement)
    last_k: int = 3  # a run's final score: the mean of its last k evaluations
    n_resamples: int = 5000  # bootstrap resamples
    seed: int = 0  # the bootstrap's seed (buv.seeding streams "report.*"): the report is deterministic
    out_dir: Path | None = None  # default: the sweep dir
    format: str = "png"  # figure format: png | pdf | svg
    titles: bool = False  # descriptive figure titles (off: captions belong to the document)
    extra: dict = field(default_factory=dict)
    # Not an option: the nested config whose values fill the keys a run's config lacks
    # (``buv.report.runs.find_runs``); the command passes the schema's defaults.
    defaults: dict | None = None

    def validate(self) -> None:
        if self.format not in FORMATS:
            raise ReportError(f"format={self.format!r} is not allowed: format must be one of "
                              f"{FORMATS}")
        if not (isinstance(self.last_k, int) and self.last_k >= 1):
            raise ReportError(f"last_k={self.last_k!r} is not allowed: last_k must be an integer "
                              ">= 1")
        if not (isinstance(self.n_resamples, int) and self.n_resamples >= 10):
            raise ReportError(f"n_resamples={self.n_resamples!r} is not allowed: n_resamples must "
                              "be an integer >= 10")
