"""`windtwin main` (the default job): what it does when the twin never takes a step."""

from __future__ import annotations

import argparse

import pytest

pytest.importorskip("rclpy")


def test_a_run_that_never_stepped_is_not_plotted_and_keeps_the_bring_up_s_status(tmp_path, monkeypatch, capsys):
    import windtwin.cosim.plots as plots
    import windtwin_ros.bringup as bringup
    from windtwin.cli import main_job

    bag = tmp_path / "run.mcap"

    def failed_bring_up(config, **kw):
        bag.write_bytes(b"")  # the recorder made its file, nothing in it
        return bringup.Summary(layout="processes", namespaces=["/wt1"], step_ns=10_000_000, n_steps=100,
                               steps=0, exit_code=2, problems=["node /wt1/aero exited with status 2"])

    plotted = []
    monkeypatch.setattr(bringup, "run", failed_bring_up)
    monkeypatch.setattr(plots, "plot_bag", lambda *a, **k: plotted.append(a) or [])
    args = argparse.Namespace(config=None, duration=1.0, layout="processes", bag=str(bag), out=str(tmp_path / "p"))
    assert main_job.run(args) == 2
    assert plotted == []
    assert "no plots: the twin did not take a step" in capsys.readouterr().out
