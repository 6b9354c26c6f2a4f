"""``python -m buv.report <sweep dir>``: aggregate a training multirun into ``report.md`` and figures.

    python -m buv.train -m algo=<a>,<b>,<c> supervision=pid,none seed=0,1,2,3,4
    python -m buv.report runs/multirun/<date>/<time>            # writes report.md + figures there
    python -m buv.report runs/multirun/<date>/<time> --last-k 5 --format pdf --out reports/fig7

By job: ``runs`` finds and groups the runs of a sweep, ``stats`` holds the statistics (final
scores over the last k evaluations, mean and IQM with stratified bootstrap CIs, probability of
improvement, performance profiles -- rliable's, resampled by ``bootstrap``; Kaplan-Meier medians
of the censored frames to a threshold -- scipy; the exact permutation tests, permutation
intervals, the permutation log-rank test and Holm's adjustment behind every verdict), ``figures``
draws, ``markdown`` writes
``report.md``, ``cli`` parses the command line, and ``claims`` builds ``docs/results.md``'s claims
table from all the committed results (``python -m buv.report.claims docs/results``).

A study dir (``study.json``: ``python -m buv.experiments.table3`` / ``.gompertz``) is not a sweep:
``python -m buv.report <study dir>`` rebuilds its ``table.md`` from ``episodes.csv`` alone
(``buv.experiments.studies.report_study``).
"""

from buv.lazy import lazy_names

_LAZY = {"ReportConfig": "buv.report.config", "build_report": "buv.report.markdown",
         "ReportError": "buv.report.runs", "Run": "buv.report.runs", "find_runs": "buv.report.runs"}


# build_report pulls in the statistics, matplotlib and torch: imported on first use, so that
# the command line (python -m buv.report --help) is built without them
__getattr__ = lazy_names(__name__, _LAZY)


__all__ = ["ReportConfig", "ReportError", "Run", "build_report", "find_runs"]
