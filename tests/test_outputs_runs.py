"""OpenFAST channels of an offline run: the channels against the bag, the exported .outb/.out/.csv
read back with openfast-io and welib (the OpenFAST team's and NREL's readers), and the
`export`, `stats` and `plot` commands."""

import csv
import json
import math
import shutil

import numpy as np
import pytest

from windtwin.cli import main
from windtwin.cosim.runs import bag_series
from windtwin.outputs.channels import CHANNELS, read_channels
from windtwin.outputs.writers import write_channels

DURATION_S = 3.0


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """The embedded default: the NREL 5-MW on the modal structure (structure.model: auto)."""
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    assert main(["simulate", "--duration", str(DURATION_S), "--out", str(path), "--quiet"]) == 0
    return path


@pytest.fixture(scope="module")
def channels(bag):
    return read_channels(bag)


@pytest.fixture(scope="module")
def chain_bag(tmp_path_factory):
    """The same run on the paper's flap chain."""
    folder = tmp_path_factory.mktemp("chain")
    config = folder / "chain.yaml"
    config.write_text("structure: {model: chain}\n")
    path = folder / "run.mcap"
    assert main(["simulate", "--config", str(config), "--duration", str(DURATION_S), "--out", str(path),
                 "--quiet"]) == 0
    return path


# what only the chain gives: the root forces of its rotor/tower bond and the force on the tower top
CHAIN_ONLY = {"YawBrFxp", "RootFxc1", "RootFxc2", "RootFxc3"}


def _assert_channels_are_the_series(channels, series):
    assert len(channels.time) == int(DURATION_S * 100) + 1
    assert channels.time == pytest.approx(series["t_rotor_speed"], abs=1e-12)
    expected = {
        "Wind1VelX": series["wind_speed"],
        "RotSpeed": series["rotor_speed"] * 30 / math.pi,
        "GenSpeed": series["generator_speed"] * 30 / math.pi,
        "BldPitch1": np.degrees(series["pitch"]),
        "BldPitch3": np.degrees(series["pitch"]),
        "GenPwr": series["electrical_power"] / 1e3,
        "GenTq": series["generator_torque"] / 1e3,
        "RotTorq": series["lss_torque"] / 1e3,
        "TTDspFA": series["tower_top_fa"],
    }
    for name, values in expected.items():
        assert channels.column(name) == pytest.approx(values, rel=1e-12, abs=1e-12), name
    tips = [channels.column(f"OoPDefl{b}") for b in (1, 2, 3)]
    assert np.mean(tips, axis=0) == pytest.approx(series["blade_tip_flap"], rel=1e-12)


def test_channels_equal_the_bag_series(bag, channels):
    series = bag_series(bag)  # the plots' own reader of the same topics (log times, SI units)
    assert channels.names == tuple(c.name for c in CHANNELS if c.name not in CHAIN_ONLY)
    assert set(channels.missing) == CHAIN_ONLY
    _assert_channels_are_the_series(channels, series)
    # the shaft force is the aerodynamic thrust plus the rotor's weight along the tilted shaft:
    # 110 t (Jonkman 2009, Table 1-1) x g x sin(5 deg) = 94.0 kN, less what coning and the
    # blades' deflection turn away from the shaft
    weight = 110_000.0 * 9.80665 * math.sin(math.radians(5.0))
    along = channels.column("RotThrust") * 1e3 - channels.column("RtAeroFxh")
    assert np.mean(along) == pytest.approx(weight, rel=0.05)


def test_chain_channels_equal_the_bag_series(chain_bag):
    chain = read_channels(chain_bag)
    # every channel the chain structure gives; the modal structure's own are missing
    modal_only = {c.name for c in CHANNELS if c.source is None and c.modal is not None}
    assert chain.names == tuple(c.name for c in CHANNELS if c.name not in modal_only)
    assert set(chain.missing) == modal_only
    _assert_channels_are_the_series(chain, bag_series(chain_bag))
    # the tower holds the three root forces of the step before (the coupling's hold); the
    # thrust channels are one quantity in kN and N
    roots = sum(chain.column(f"RootFxc{b}") for b in (1, 2, 3))
    assert chain.column("YawBrFxp")[1:] == pytest.approx(roots[:-1], rel=1e-9)
    assert chain.column("RotThrust") * 1e3 == pytest.approx(chain.column("RtAeroFxh"), rel=1e-12)


def test_azimuth_advances_with_the_rotor_speed(channels):
    azimuth = channels.column("Azimuth")
    assert azimuth.min() >= 0 and azimuth.max() < 360
    turned = np.unwrap(np.radians(azimuth))
    rpm = channels.column("RotSpeed")
    mean_speed = np.mean((rpm[1:] + rpm[:-1]) / 2) * 2 * math.pi / 60  # rad/s
    assert turned[-1] - turned[0] == pytest.approx(mean_speed * DURATION_S, rel=1e-3)


def lsb_tolerance(values: np.ndarray) -> np.ndarray:
    """One 16-bit step of each channel's range plus single-precision rounding (WrBinFAST packs
    in float32)."""
    return np.ptp(values, axis=0) / 65535 + 2e-7 * np.abs(values).max(axis=0) + 1e-12


@pytest.mark.parametrize("file_id", [1, 2, 3, 4])
def test_outb_read_by_openfast_io_equals_the_bag(tmp_path, channels, file_id):
    from openfast_io.FAST_output_reader import FASTOutputFile

    path = write_channels(tmp_path / "run.outb", channels, outb_id=file_id)
    read = FASTOutputFile(str(path))
    assert read.info["attribute_names"] == list(channels.names)
    assert read.info["attribute_units"] == [u.strip("()") for u in channels.units]
    assert read.data.shape == channels.values.shape
    tolerance = np.zeros(len(channels.names)) + 1e-12 if file_id == 3 else lsb_tolerance(channels.values)
    tolerance[0] = 1e-9 if file_id != 1 else DURATION_S / 131071  # packed time: 17 bits over the run
    error = np.abs(read.data - channels.values).max(axis=0)
    for name, err, tol in zip(channels.names, error, tolerance):
        assert err <= tol, (name, err, tol)


@pytest.mark.parametrize("file_id", [1, 2, 3, 4])
def test_outb_read_by_welib_equals_the_bag(tmp_path, channels, file_id):
    weio = pytest.importorskip("welib.weio.fast_output_file")
    path = write_channels(tmp_path / "run.outb", channels, outb_id=file_id)
    # welib 4.2.0 scales FileID 3 with column arrays of the wrong shape unless it reads by buffer
    frame = weio.FASTOutputFile(str(path), use_buffer=file_id == 3).toDataFrame()
    assert list(frame.columns) == [f"{n}_[{u.strip('()')}]" for n, u in zip(channels.names, channels.units)]
    tolerance = np.zeros(len(channels.names)) + 1e-12 if file_id == 3 else lsb_tolerance(channels.values)
    tolerance[0] = 1e-9 if file_id != 1 else DURATION_S / 131071
    assert np.all(np.abs(frame.to_numpy() - channels.values).max(axis=0) <= tolerance)


def test_out_text_read_by_openfast_io_and_welib_equals_the_bag(tmp_path, channels):
    from openfast_io.FAST_output_reader import FASTOutputFile

    path = write_channels(tmp_path / "run.out", channels)
    read = FASTOutputFile(str(path))
    assert read.info["attribute_names"] == list(channels.names)
    assert read.info["attribute_units"] == [u.strip("()") for u in channels.units]
    assert read.info["description"].startswith("Description from the windtwin run: windtwin run run.mcap")
    assert read.data == pytest.approx(channels.values, rel=1e-8, abs=1e-12)
    weio = pytest.importorskip("welib.weio.fast_output_file")
    frame = weio.FASTOutputFile(str(path)).toDataFrame()
    assert frame.to_numpy() == pytest.approx(channels.values, rel=1e-8, abs=1e-12)
    lines = path.read_text().splitlines()
    assert lines[0] == "" and lines[1].startswith("Predictions were generated by windtwin")
    assert lines[6].split("\t")[0] == "Time      " and "\t" in lines[8]


def test_csv_has_names_then_units_then_the_steps(tmp_path, channels):
    path = write_channels(tmp_path / "run.csv", channels)
    rows = list(csv.reader(path.open()))
    assert rows[0] == list(channels.names)
    assert rows[1] == list(channels.units) and rows[1][2] == "(rpm)"
    assert np.array(rows[2:], dtype=float) == pytest.approx(channels.values, rel=1e-8, abs=1e-12)


def test_export_command(bag, channels, tmp_path, capsys):
    from openfast_io.FAST_output_reader import FASTOutputFile

    assert main(["export", str(bag), "--format", "outb", "-o", str(tmp_path / "a.outb")]) == 0
    assert "31 channels x 301 steps (outb, FileID 4)" in capsys.readouterr().out
    assert FASTOutputFile(str(tmp_path / "a.outb")).info["attribute_names"] == list(channels.names)
    assert main(["export", str(bag), "-o", str(tmp_path / "b.csv"), "--channels", "GenPwr,RotSpeed"]) == 0
    assert next(csv.reader((tmp_path / "b.csv").open())) == ["Time", "GenPwr", "RotSpeed"]
    assert main(["export", str(bag), "-o", str(tmp_path / "b.txt")]) == 2
    assert main(["export", str(bag), "--namespace", "wt9", "-o", str(tmp_path / "c.out")]) == 2
    err = capsys.readouterr().err
    assert "--format = 'txt': expected one of outb, out, csv" in err
    assert "--namespace = 'wt9': expected one of the bag's namespaces: wt1" in err
    assert main(["export", str(tmp_path / "none.mcap"), "-o", str(tmp_path / "c.out")]) == 2


def test_stats_command_text_and_json(bag, channels, capsys):
    assert main(["stats", str(bag), "--json", "--start", "1"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert list(stats) == list(channels.names[1:])
    window = channels.window(1.0)
    speed = window.column("RotSpeed")
    row = stats["RotSpeed"]
    assert set(row) == {"mean", "std", "min", "max", "del", "m", "unit"}
    assert row["mean"] == pytest.approx(speed.mean(), rel=1e-5) and row["max"] == pytest.approx(speed.max(), rel=1e-5)
    assert row["m"] == 3 and stats["OoPDefl1"]["m"] == 10 and stats["TTDspFA"]["m"] == 4
    assert row["del"] > 0 and stats["Azimuth"]["del"] is None
    assert main(["stats", str(bag), str(bag), "--channels", "GenPwr", "--channels", "TTDspFA"]) == 0
    text = capsys.readouterr().out
    assert text.count(f"{bag} (/wt1): 0 to 3 s") == 2
    assert "GenPwr     kW" in text and "TTDspFA    m" in text and "RotSpeed" not in text
    assert main(["stats", str(bag), "--channels", "RotSped"]) == 2
    assert "--channels = 'RotSped'" in capsys.readouterr().err


def test_plot_overlays_runs_with_psds(bag, tmp_path, capsys):
    other = tmp_path / "b" / bag.name
    other.parent.mkdir()
    shutil.copy(bag, other)
    out = tmp_path / "plots"
    assert main(["plot", str(bag), str(other), "--out", str(out), "--psd"]) == 0
    written = capsys.readouterr().out.split()
    stems = ["wind", "rotor_speed", "generator_speed", "pitch", "generator_torque", "power", "thrust",
             "tower_top_fa", "blade_tip_flap", "lss_torque"]
    assert sorted(written) == sorted([str(out / f"{s}.png") for s in stems]
                                     + [str(out / f"psd_{s}.png") for s in stems]
                                     + [str(out / "energy_residual.png")])
    for path in written:
        assert open(path, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    from windtwin.cosim.plots import run_labels

    assert run_labels([bag, other]) == [str(bag), str(other)]  # same file names: paths
    assert run_labels(["a/x.mcap", "b/y.mcap"]) == ["x.mcap", "y.mcap"]
    assert main(["plot", str(bag), "--out", str(tmp_path / "one")]) == 0  # the one-bag form still works
    assert len(capsys.readouterr().out.split()) == len(stems) + 1


def test_namespace_selects_the_turbine_of_a_two_turbine_bag(bag, channels, tmp_path):
    from windtwin.bag.cdr import decode, encode
    from windtwin.bag.reader import read_messages
    from windtwin.bag.writer import BagWriter
    from windtwin.errors import InputError

    # a second turbine /wt0: a copy of /wt1 whose rotor turns twice as fast
    two = tmp_path / "two.mcap"
    with BagWriter(str(two)) as writer:
        for topic, type_name, log_time, payload in read_messages(str(bag)):
            writer.add_topic(topic, type_name)
            writer.write(topic, payload, log_time)
            if topic.startswith("/wt1/"):
                if topic.endswith("drivetrain/state"):
                    msg = decode(type_name, payload)
                    msg["velocity"][0] *= 2
                    payload = encode(type_name, msg)
                copy = topic.replace("/wt1/", "/wt0/")
                writer.add_topic(copy, type_name)
                writer.write(copy, payload, log_time)
    assert read_channels(two, "/wt1").values == pytest.approx(channels.values, rel=1e-15)
    first = read_channels(two)  # /wt0 sorts first
    assert first.namespace == "/wt0"
    assert first.column("RotSpeed") == pytest.approx(2 * channels.column("RotSpeed"), rel=1e-12)
    assert first.column("GenSpeed") == pytest.approx(channels.column("GenSpeed"), rel=1e-12)
    with pytest.raises(InputError, match="one of the bag's namespaces: wt0, wt1"):
        read_channels(two, "wt9")
