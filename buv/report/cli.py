"""The command line of ``python -m buv.report`` (see ``buv.report``): options -> ``ReportConfig``."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from buv.report.config import FORMATS, ReportConfig
from buv.report.runs import ReportError

log = logging.getLogger("buv.report")


def _prog(module_form: str) -> str:
    """The usage line's name: the console script's (``buv-report``) when run as one."""
    name = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else ""
    return name if name.startswith("buv-") else module_form


def main(argv: list[str] | None = None) -> int:
    """Parse, then import what the command does (the statistics, the figures, a study's stack
    and torch with it): ``--help`` and a usage error answer at once."""
    d = ReportConfig()
    p = argparse.ArgumentParser(prog=_prog("python -m buv.report"),
                                description="Aggregate a training multirun into report.md and figures, or "
                                "rebuild a study dir's table.md.")
    p.add_argument("sweep_dir", help="a multirun dir of python -m buv.train -m (or one run dir), "
                   "or a study dir (study.json: its table.md is rebuilt from episodes.csv)")
    p.add_argument("--threshold", type=float, default=d.threshold,
                   help=f"score to reach for 'frames to threshold' ({d.threshold})")
    p.add_argument("--metric", default=d.metric,
                   help=f"metrics.csv column for the threshold, profiles, P(improvement) ({d.metric})")
    p.add_argument("--last-k", type=int, default=d.last_k,
                   help=f"a run's final score: the mean of its last k evaluations ({d.last_k})")
    p.add_argument("--resamples", type=int, default=d.n_resamples,
                   help=f"bootstrap resamples ({d.n_resamples})")
    p.add_argument("--seed", type=int, default=d.seed, help="bootstrap seed (0)")
    p.add_argument("--format", choices=FORMATS, default=d.format, help="figure format (png)")
    p.add_argument("--titles", action="store_true", help="descriptive figure titles (off)")
    p.add_argument("--out", default=None, help="output dir (default: the sweep dir)")
    a = p.parse_args(argv)
    import torch

    from buv.config import schema_defaults
    from buv.experiments.studies import STUDY_FILE
    from buv.report.markdown import build_report

    torch.set_num_threads(1)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if (Path(a.sweep_dir) / STUDY_FILE).is_file():
        return _study(Path(a.sweep_dir), Path(a.out) if a.out else None)
    cfg = ReportConfig(threshold=a.threshold, metric=a.metric, last_k=a.last_k,
                       n_resamples=a.resamples, seed=a.seed, out_dir=Path(a.out) if a.out else None,
                       format=a.format, titles=a.titles, defaults=schema_defaults())
    try:
        res = build_report(a.sweep_dir, cfg)
    except ReportError as err:
        print(f"report error: {err}", file=sys.stderr)
        return 2
    log.info("wrote %s (%d runs, figures: %s)", res["report"], res["runs"], ", ".join(res["figures"]))
    return 0


def _study(study_dir: Path, out: Path | None) -> int:
    """A study dir of ``buv.experiments.table3``/``.gompertz``: its table from episodes.csv alone
    (``buv.experiments.studies.report_study``), written to ``table.md`` (in ``out`` if given)."""
    from buv.experiments.studies import TABLE_FILE, StudyError, report_study

    try:
        table = report_study(study_dir)
    except StudyError as err:
        print(f"report error: {err}", file=sys.stderr)
        return 2
    out = out or study_dir
    out.mkdir(parents=True, exist_ok=True)
    (out / TABLE_FILE).write_text(table)
    print(table, end="")
    log.info("wrote %s", out / TABLE_FILE)
    return 0
