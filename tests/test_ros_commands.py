"""The command lines of the ROS tools: defined once in windtwin_ros.commands, registered by the core.

`windtwin monitor`, `topics`, `record` and `replay` take the options the ROS package defines
(the same as its console scripts `windtwin_monitor`, `windtwin_record`, `windtwin_replay`);
the ROS package does not import windtwin.cli; `windtwin` still lists and explains these
commands where rclpy or the ROS package is missing. No ROS graph is started here.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from windtwin.cli import build_parser, main

commands = pytest.importorskip("windtwin_ros.commands")


def options(parser: argparse.ArgumentParser) -> dict:
    """Option string (or positional name) -> (default, type, nargs, help) of a parser."""
    out = {}
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        for name in action.option_strings or [action.dest]:
            out[name] = (action.default, action.type, action.nargs, action.help)
    return out


def subcommand(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def script(add_arguments) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser


@pytest.mark.parametrize("name,add,run", [
    ("monitor", commands.add_monitor_arguments, commands.run_monitor),
    ("topics", commands.add_topics_arguments, commands.run_topics),
    ("record", commands.add_record_arguments, commands.run_record),
])
def test_windtwin_subcommands_take_the_ros_packages_options(name, add, run):
    assert options(subcommand(name)) == options(script(add))
    assert subcommand(name).get_default("func") is run


def test_replay_is_play_mode_plus_drive():
    replay, play = options(subcommand("replay")), options(script(commands.add_play_arguments))
    assert {k: replay[k] for k in play} == play
    assert set(replay) - set(play) == {"--drive", "--config", "--layout", "--duration", "--record", "--overwrite",
                                       "--twin-factory"}


def test_the_ros_package_does_not_import_the_core_cli():
    code = ("import sys\n"
            "import windtwin_ros.commands, windtwin_ros.monitor, windtwin_ros.recorder, windtwin_ros.replay\n"
            "print(sorted(m for m in sys.modules if m.startswith('windtwin.cli')))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_without_rclpy_the_commands_are_listed_and_say_what_is_missing(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rclpy", None)
    assert main(["--help"]) == 0
    assert "monitor" in capsys.readouterr().out
    for argv in (["monitor", "--once"], ["topics"], ["record", "-a", "-o", "x.mcap"], ["replay", "x.mcap"],
                 ["up"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "rclpy installed" in err, argv


def test_without_the_ros_package_the_commands_say_what_is_missing(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "windtwin_ros", None)
    for argv in (["monitor", "--once", "--json"], ["topics", "--help"], ["replay", "x.mcap", "--rate", "2"],
                 ["up"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "windtwin_ros" in err and "expected" in err, argv


def test_seconds_must_be_positive_finite_and_bounded(capsys):
    from windtwin.argparsing import cli_number

    seconds = cli_number("wall_s")
    assert seconds("0.5") == 0.5 and cli_number("wall_s") is seconds  # one type per bound
    for text in ("0", "-1", "inf", "nan", "soon", "1e12"):
        with pytest.raises(argparse.ArgumentTypeError, match="expected a number above 0"):
            seconds(text)
    for argv in (["monitor", "--duration", "nan"], ["topics", "--duration", "-1"],
                 ["record", "-a", "-o", "x.mcap", "--duration", "inf"], ["replay", "x.mcap", "--rate", "0"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "expected" in err and argv[-2] in err, argv
