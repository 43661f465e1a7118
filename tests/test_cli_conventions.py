"""What every command owes its user: one naming scheme for JSON keys, rounded figures with units
in text, a quiet end on a closed pipe, help on every flag, and the small mended quirks
(`simulate --overwrite`, `bag-digest --topics ... BAG`, a start epoch for log times)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from windtwin.bag import open_bag, read_messages
from windtwin.bag.cdr import header_stamp_ns
from windtwin.bag.reader import payload_digest
from windtwin.cli import build_parser, main
from windtwin.terminal import UNIT_SUFFIXES, figure, split_key

KEY = re.compile(r"^[a-z][a-z0-9_]*$")
DIMENSIONLESS = {"cp", "ct", "cq", "tsr", "real_time_factor", "steps", "converged", "region", "turbine", "bag",
                 "n_elements", "namespace", "nodes", "missing", "messages", "total", "bonds", "blade_nodes",
                 "blade_edges", "notes", "frequencies", "blade", "drivetrain", "tower", "plots", "curve", "files",
                 "openfast"}


def keys_of(data, into=None):
    """Every key of nested JSON objects, but those of parameter tables and per-name maps."""
    into = set() if into is None else into
    if isinstance(data, dict):
        for key, value in data.items():
            into.add(key)
            if key not in ("blade", "drivetrain", "tower", "bonds", "nodes", "messages", "blade_tip_flap_m",
                           "energy_residual_j", "frequencies", "openfast"):  # openfast: channel names
                keys_of(value, into)
    elif isinstance(data, list):
        for item in data:
            keys_of(item, into)
    return into


def check_scheme(keys):
    for key in keys:
        assert KEY.match(key), key  # snake_case, lowercase: no kNm / kW / J
        if key not in DIMENSIONLESS:
            assert any(key.endswith(s) for s, _ in UNIT_SUFFIXES) or key.endswith("_err"), key


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_json_keys_follow_one_scheme_across_commands(capsys, tmp_path):
    steady = run_json(capsys, "steady", "--wind", "8", "--json")
    bem = run_json(capsys, "bem", "--preset", "nrel5mw", "--tsr", "7.5", "--pitch", "0", "--json")
    turbine = run_json(capsys, "turbine", "--preset", "nrel5mw", "--json")
    simulate = run_json(capsys, "simulate", "--duration", "0.2", "--out", str(tmp_path / "s.mcap"), "--quiet")
    for data in (steady, bem, turbine, simulate):
        check_scheme(keys_of(data))
    # the same quantity has the same name everywhere
    assert {"generator_torque_knm", "wind_speed_m_s", "rotor_speed_rpm", "electrical_power_kw",
            "blade_tip_flap_m", "tower_top_fa_m"} <= set(steady)
    assert {"wind_speed_m_s", "rotor_speed_rpm", "aero_power_w", "aero_torque_nm"} <= set(bem)
    assert "sim_time_s" in simulate and "energy_residual_j" in simulate


def test_the_monitor_dashboard_uses_the_same_names():
    pytest.importorskip("rclpy")
    from windtwin_ros import monitor

    dash = monitor.summarize({}, [])
    check_scheme(keys_of(dash))
    assert {"generator_torque_knm", "electrical_power_kw", "tower_top_fa_m", "blade_tip_flap_m",
            "wind_speed_m_s", "energy_residual_j"} <= set(dash)


def test_text_output_has_rounded_figures_and_units(capsys):
    assert main(["steady", "--wind", "12"]) == 0
    text = capsys.readouterr().out
    # no float noise such as 4999.9998399999995: at most 6 significant digits in any figure
    for number in re.findall(r"\d[\d.]*(?:e[+-]?\d+)?", text):
        digits = number.split("e")[0].replace(".", "").lstrip("0")
        assert len(digits) <= 6, number
    assert "TwrBsMyt" in text  # the modal structure's OpenFAST channels (structure.model: auto)
    lines = dict(re.split(r"\s{2,}", line.strip(), maxsplit=1) for line in text.splitlines())
    assert lines["electrical power"] == "5000 kW" and lines["rotor speed"] == "12.1 rpm"
    assert lines["generator torque"].endswith(" kN m") and lines["wind speed"] == "12 m/s"
    assert main(["turbine", "--preset", "nrel5mw"]) == 0
    text = capsys.readouterr().out
    assert "I1 = 9762.32 kg" in text and "K_ls = 8.67637e+08 N m/rad" in text and "n_g = 97," in text


def test_figures_and_keys_helpers():
    assert figure(4999.9998399999995) == "5000" and figure(0.47965103) == "0.47965"
    assert figure(1.2868953507127597e-07) == "1.2869e-07" and figure(True) == "yes" and figure(123456.7) == "123457"
    assert split_key("generator_torque_knm") == ("generator torque", "kN m")
    assert split_key("wind_speed_m_s") == ("wind speed", "m/s") and split_key("tsr") == ("tsr", "")


def test_every_flag_of_replay_and_up_has_help():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in ("replay", "up", "record", "simulate", "study"):
        for action in sub.choices[name]._actions:
            if action.dest != "help":
                assert action.help, (name, action.option_strings or action.dest)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "run.mcap"
    assert main(["simulate", "--duration", "0.3", "--out", str(path), "--quiet"]) == 0
    return path


def test_simulate_refuses_an_existing_bag_unless_overwrite(bag, capsys):
    capsys.readouterr()
    assert main(["simulate", "--duration", "0.1", "--out", str(bag), "--quiet"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    copy = bag.with_name("copy.mcap")
    copy.write_bytes(bag.read_bytes())
    assert main(["simulate", "--duration", "0.1", "--out", str(copy), "--quiet", "--overwrite"]) == 0
    assert open_bag(copy).info().end_ns == 100_000_000


def test_bag_digest_takes_the_bag_after_topics(bag, capsys):
    capsys.readouterr()
    assert main(["bag-digest", str(bag), "--topics", "/wt1/wind/inflow", "/clock"]) == 0
    after = capsys.readouterr().out
    assert main(["bag-digest", "--topics", "/wt1/wind/inflow", "/clock", str(bag)]) == 0
    assert capsys.readouterr().out == after == payload_digest(bag, ["/wt1/wind/inflow", "/clock"]) + "\n"


@pytest.mark.parametrize("argv", [["bag-info", "--json"], ["bag-info"], ["bag-digest"]])
def test_a_closed_pipe_ends_quietly(bag, argv):
    # `true` exits at once, long before Python has started: every write meets a closed pipe
    shell = f"{sys.executable} -m windtwin {' '.join(argv)} {bag} | true; exit ${{PIPESTATUS[0]}}"
    done = subprocess.run(["bash", "-c", shell], capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stderr) == (141, "")  # 128 + SIGPIPE, and no traceback


def test_a_start_epoch_offsets_log_times_and_keeps_the_stamps(bag, tmp_path):
    dated = tmp_path / "dated.mcap"
    assert main(["simulate", "--duration", "0.3", "--out", str(dated), "--quiet",
                 "--start-epoch", "2024-06-01T12:00:00Z"]) == 0
    epoch = 1_717_243_200_000_000_000  # 2024-06-01T12:00:00Z in ns since 1970
    assert open_bag(dated).info().start_ns == epoch
    topics = ["/wt1/wind/inflow", "/wt1/aero/loads", "/clock"]
    plain = list(read_messages(bag, topics))
    shifted = list(read_messages(dated, topics))
    assert [m.payload for m in shifted] == [m.payload for m in plain]  # the header stamps stay simulated time
    assert [m.log_time_ns - epoch for m in shifted] == [m.log_time_ns for m in plain]
    assert header_stamp_ns(shifted[0].payload) == 0
    assert open_bag(bag).info().start_ns == 0  # without one: today's bytes (tests/test_regression_digests.py)


class Terminal:
    """A stream that says it is a terminal."""

    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, text):
        self.text += text

    def flush(self):
        pass


def test_progress_redraws_on_a_terminal_and_writes_lines_only_when_asked():
    from windtwin.terminal import Progress

    now = [0.0]
    tty = Terminal()
    bar = Progress("simulate", 100, stream=tty, clock=lambda: now[0])
    for k in range(101):
        now[0] = k * 0.01
        bar.update(k)
    bar.close()
    frames = tty.text.split("\r")[1:]
    assert 5 <= len(frames) <= 7  # at most 5 redraws a second over 1 s, and the last
    assert frames[-1].startswith("simulate: [########################] 100 % (100/100 steps, 1.0 s)")
    assert tty.text.endswith("\n")

    class Pipe(Terminal):
        def isatty(self):
            return False

    quiet, lines = Pipe(), Pipe()
    for stream, enabled in ((quiet, None), (lines, True)):
        bar = Progress("record", None, unit="messages", stream=stream, clock=lambda: now[0], enabled=enabled)
        for k in range(12):
            now[0] = 5.0 * k
            bar.update(10 * k)
        bar.close()
    assert quiet.text == ""  # not a terminal, not asked: nothing
    assert lines.text.splitlines()[:2] == ["record: 0 messages (0.0 s)", "record: 10 messages (5.0 s)"]


def test_progress_lines_go_to_stderr_and_leave_the_json_alone(tmp_path, capsys):
    assert main(["simulate", "--duration", "0.2", "--out", str(tmp_path / "p.mcap"), "--progress"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["steps"] == 20
    lines = captured.err.splitlines()
    assert len(lines) == 11 and lines[5].startswith("simulate:  50 % (10/20 steps")


def _subcommands(parser):
    return next(a for a in parser._actions if a.dest == "command").choices


def test_the_command_table_is_what_the_modules_register_and_a_command_parses_alone():
    """`COMMAND_MODULES` names every command its module registers, in `--help`'s order; the
    parser built for one command (its module only) gives that command the same help as the
    whole parser, and a name of no command gets the whole parser."""
    from windtwin.cli import COMMAND_MODULES

    whole = _subcommands(build_parser())
    assert list(whole) == [c for commands in COMMAND_MODULES.values() for c in commands]
    for module, commands in COMMAND_MODULES.items():
        alone = _subcommands(build_parser(commands[0]))
        assert list(alone) == list(commands), module
        for command in commands:
            assert alone[command].format_help() == whole[command].format_help(), command
    assert list(_subcommands(build_parser("no-such-command"))) == list(whole)
    assert list(_subcommands(build_parser("--help"))) == list(whole)


def test_a_command_imports_no_other_commands_module():
    code = ("import sys; from windtwin.cli import main; code = main(['simulate', '--help']); "
            "print(sorted(m for m in sys.modules if m.startswith('windtwin.cli.')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "['windtwin.cli.sim_cmd']"
