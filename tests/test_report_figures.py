"""The report's figures as a referee reads them: configurations by their short names, the interval
stated on the figure, rates from 0, the key outside the data, a labelled threshold, one band per
panel; and ``python -m buv.report`` without rliable and arch (a test dependency only: the reference
of ``buv.report.bootstrap``)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import ROOT, cli_env, synthetic_sweep

from buv.report import ReportConfig, build_report, figures
from buv.report.labels import short_label, short_labels


@pytest.mark.parametrize("group, label", [
    ("+fig7_algo=ddpg supervision=pid", "DDPG + PID"),
    ("+fig7_algo=td3 supervision=none", "TD3"),
    ("algo=crossq", "CrossQ"),
    ("+table2_method=method4", "Method 4"),
    ("experiment=method2 seed=3", "Method 2, seed=3"),
    ("supervision=pid", "PID supervision"),
    ("supervision=none task=line", "no supervision, task=line"),
    ("experiment=robust", "robust"),
    ("supervision.enabled=True supervision.pro0=1.0", "supervision.enabled=True supervision.pro0=1.0"),
    ("all runs", "all runs"),
])
def test_short_labels_from_the_preset_names(group, label):
    assert short_label(group) == label


def test_groups_that_would_share_a_short_name_keep_their_overrides():
    groups = ["algo=td3 supervision=pid", "+fig7_algo=td3 supervision=pid", "algo=sac"]
    assert short_labels(groups) == {groups[0]: groups[0], groups[1]: groups[1], "algo=sac": "SAC"}


def _texts(fig) -> list[str]:
    out = [t.get_text() for t in fig.findobj(lambda o: hasattr(o, "get_text"))]
    return [t for t in out if t]


def test_figures_name_the_configurations_state_the_interval_and_keep_keys_off_the_data(
        tmp_path, monkeypatch):
    drawn = {}
    save = figures._save

    def keep(fig, path):
        fig.canvas.draw()
        drawn[path.stem] = (fig, _texts(fig), [ax.get_window_extent() for ax in fig.axes],
                            [lg.get_window_extent() for lg in fig.legends],
                            [(ax.get_ylabel(), ax.get_ylim()) for ax in fig.axes])
        return save(fig, path)

    monkeypatch.setattr(figures, "_save", keep)
    build_report(synthetic_sweep(tmp_path / "sweep"), ReportConfig(n_resamples=50))
    assert set(drawn) == {"learning_curves_frames", "learning_curves_wall_time", "final_scores",
                          "performance_profile"}
    for name, (fig, texts, axes, legends, ylims) in drawn.items():
        joined = " | ".join(texts)
        assert "PID supervision" in joined and "no supervision" in joined, name
        assert "supervision=pid" not in joined, name
        assert "95%" in joined and "n = 4 seeds" in joined or name == "performance_profile", name
        assert "95% stratified bootstrap CI" in joined or name.startswith("learning"), name
        for lg in legends:  # every key outside every panel
            assert not any(lg.overlaps(ax) for ax in axes), name
        for ax in fig.axes:
            assert ax.get_legend() is None, name  # no key drawn inside a panel
        for ylabel, (lo, _) in ylims:
            if "success" in ylabel or "fraction" in ylabel:
                assert lo == 0, (name, ylabel)
    curves = drawn["learning_curves_frames"]
    assert "threshold 0.9" in curves[1] and "success threshold 0.9" in curves[1]
    assert "pointwise 95% bootstrap CI of the mean over n = 4 seeds" in " ".join(curves[1])
    assert len(curves[2]) == 3 * 2  # small multiples: a row per metric, a column per configuration
    for ax in curves[0].axes:  # one band per panel
        assert len(ax.collections) <= 1


def test_report_command_needs_no_rliable(tmp_path):
    sweep = synthetic_sweep(tmp_path / "sweep")
    # rliable and arch made unimportable: the report must not need them
    code = ("import sys; sys.modules.update(rliable=None, arch=None); from buv.report.cli import "
            "main; raise SystemExit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, str(sweep), "--resamples", "50"],
                          cwd=ROOT, env=cli_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    assert "wrote " in out and "Traceback" not in out, out[-3000:]
