"""OpenFAST channels without a bag: the table against OpenFAST's own list, the collector,
WrBinFAST's packing, damage-equivalent loads of known signals against hand calculations and
the Welch PSD against Parseval."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from windtwin.errors import InputError
from windtwin.outputs.channels import CHANNELS, ChannelCollector, ChannelData, channel
from windtwin.outputs.stats import channel_stats, damage_equivalent_load, format_stats, rounded
from windtwin.outputs.writers import outb_bytes, pack_int16, write_channels

REQUIRED = ["Time", "Wind1VelX", "RotSpeed", "GenSpeed", "BldPitch1", "BldPitch2", "BldPitch3", "GenPwr",
            "GenTq", "RotThrust", "RotTorq", "TTDspFA", "OoPDefl1", "OoPDefl2", "OoPDefl3", "Azimuth"]


def openfast_outlist() -> dict[str, set[str]]:
    """{channel: units} from openfast_io's FAST_vars_out (OpenFAST's OutListParameters)."""
    from importlib.util import find_spec

    text = Path(find_spec("openfast_io.FAST_vars_out").origin).read_text()
    found: dict[str, set[str]] = {}
    for name, unit in re.findall(r"^\w+\['(\w+)'\]\s*=\s*\w+\s*#\s*(\([^)]*\))", text, flags=re.M):
        found.setdefault(name, set()).add(unit)
    return found


def test_every_channel_is_an_openfast_channel_with_openfast_units():
    outlist = openfast_outlist()
    assert len(outlist) > 1000  # the parse found OpenFAST's list
    names = [c.name for c in CHANNELS]
    assert names[0] == "Time" and set(REQUIRED) <= set(names)
    assert len(set(names)) == len(names)
    for c in CHANNELS[1:]:
        assert c.name in outlist, c.name
        assert c.unit in outlist[c.name], (c.name, c.unit, outlist[c.name])


def test_the_docs_table_lists_every_channel_with_its_unit_and_exponent():
    doc = (Path(__file__).parents[1] / "docs" / "outputs.md").read_text()
    rows = [line.split("|")[1:6] for line in doc.splitlines() if line.startswith("| ") and "(" in line]
    listed = {cells[0].strip(): (cells[1].strip(), cells[4].strip()) for cells in rows}
    for c in CHANNELS:
        m = "-" if c.woehler_m is None else f"{c.woehler_m:g}"
        assert listed.get(c.name) == (c.unit, m), c.name
    assert len(listed) == len(CHANNELS)


def test_woehler_exponents_by_component():
    for c in CHANNELS:
        if c.name.startswith(("OoPDefl", "IPDefl", "RootFxc", "RootMyc", "RootMxc")):
            assert c.woehler_m == 10
        elif c.name in ("TTDspFA", "TTDspSS", "YawBrFxp", "TwrBsMyt", "TwrBsMxt"):
            assert c.woehler_m == 4
        elif c.name in ("Time", "Azimuth"):
            assert c.woehler_m is None
        else:
            assert c.woehler_m == 3


def joint(stamp_ns, names, position=(), velocity=(), effort=()):
    return {"header": {"stamp": {"sec": stamp_ns // 10**9, "nanosec": stamp_ns % 10**9}, "frame_id": ""},
            "name": list(names), "position": list(position), "velocity": list(velocity), "effort": list(effort)}


def test_collector_scales_wraps_and_keeps_the_common_stamps():
    collector = ChannelCollector()
    for k in range(4):
        stamp = k * 10_000_000
        # azimuth 4 k rad: 0, 229.2 and 458.4 deg, shown as 98.4 deg
        collector.add("drivetrain/state", joint(stamp, ["rotor", "generator"], [4.0 * k, 0.0], [1.0, 97.0],
                                                [4e6, 4.1e4]))
        if k < 3:  # the rotor topic has one step fewer: rows only where both exist
            collector.add("rotor/state", joint(stamp, ["blade1_elem1", "blade1_elem2", "blade1_root"],
                                               [0.5, 2.5 + k, 0.0], [0, 0, 0], [0, 0, 2e5]))
    data = collector.result("test")
    assert list(data.time) == pytest.approx([0.0, 0.01, 0.02])
    assert data.column("RotSpeed") == pytest.approx([30 / math.pi] * 3)
    assert data.column("GenSpeed") == pytest.approx([97 * 30 / math.pi] * 3)
    assert data.column("RotTorq") == pytest.approx([4000.0] * 3)  # kN-m
    assert data.column("Azimuth") == pytest.approx([0.0, math.degrees(4.0), math.degrees(8.0) - 360])
    assert data.column("OoPDefl1") == pytest.approx([2.5, 3.5, 4.5])  # the outer element, not elem1
    assert data.column("RootFxc1") == pytest.approx([200.0] * 3)
    assert "OoPDefl2" in data.missing and "GenPwr" in data.missing and "GenPwr" not in data.names
    assert data.units[data.names.index("RotTorq")] == "(kN-m)"


def test_collector_without_contract_messages_and_unknown_channels_say_so():
    with pytest.raises(InputError, match="contract topics"):
        ChannelCollector().result("empty")
    with pytest.raises(InputError, match="RotSpeed"):
        channel("RotSped")


def synthetic(columns: dict[str, np.ndarray], dt: float = 0.01) -> ChannelData:
    n = len(next(iter(columns.values())))
    names = ("Time",) + tuple(columns)
    units = tuple(channel(name).unit for name in names)
    values = np.column_stack([np.arange(n) * dt] + list(columns.values()))
    return ChannelData(names, units, values, "synthetic")


def test_pack_int16_follows_wrbinfast():
    scale, offset, packed = pack_int16(np.array([[0.0, 5.0], [1.0, 5.0], [2.0, 5.0]]))
    assert scale[0] == np.float32(65535 / 2) and offset[0] == np.float32(-32768)
    # min -> -32768, max -> 32767, the middle -32768 + 32767.5 = -0.5 rounds away from zero (NINT)
    assert list(packed[:, 0]) == [-32768, -1, 32767]
    # a constant channel: slope 65535 / sqrt(eps32), and it reads back as itself
    assert scale[1] == np.float32(65535 / math.sqrt(np.finfo(np.float32).eps))
    assert (packed[:, 1] - offset[1]) / scale[1] == pytest.approx([5.0] * 3, rel=1e-6)


def test_outb_header_layout_of_fileid_4():
    data = synthetic({"RotSpeed": np.array([1.0, 2.0, 3.0]), "GenPwr": np.array([10.0, 20.0, 15.0])})
    raw = outb_bytes(data, 4)
    file_id, name_length, n_channels, n_steps, t0, dt = np.frombuffer(raw[:2], "<i2")[0], \
        np.frombuffer(raw[2:4], "<i2")[0], *np.frombuffer(raw[4:12], "<i4"), *np.frombuffer(raw[12:28], "<f8")
    assert (file_id, name_length, n_channels, n_steps) == (4, 8, 2, 3)  # "RotSpeed" is the longest
    assert (t0, dt) == (0.0, pytest.approx(0.01))
    described = raw.index(b"Predictions were generated by windtwin")
    assert raw[described - 4:described] == np.int32(len(raw[described:].split(b"Time")[0])).tobytes()
    names = raw[-(2 * 3 * 8 + 2 * 2 * 3):-(2 * 2 * 3)]
    assert names == b"Time    RotSpeedGenPwr  (s)     (rpm)   (kW)    "


def test_writers_refuse_what_openfast_files_cannot_hold(tmp_path):
    data = synthetic({"RotSpeed": np.array([1.0, np.nan, 3.0])})
    with pytest.raises(InputError, match="finite"):
        write_channels(tmp_path / "a.outb", data)
    uneven = synthetic({"RotSpeed": np.array([1.0, 2.0, 3.0])})
    uneven.values[2, 0] = 0.5
    with pytest.raises(InputError, match="constant time step"):
        write_channels(tmp_path / "a.outb", uneven, outb_id=2)
    write_channels(tmp_path / "a.outb", uneven, outb_id=1)  # FileID 1 carries the time
    with pytest.raises(InputError, match="one of outb, out, csv"):
        write_channels(tmp_path / "a.txt", data)
    long = ChannelData(("Time", "RotSpeedLonger"), ("(s)", "(rpm)"), np.zeros((2, 2)), "x")
    with pytest.raises(InputError, match="at most 10 characters"):
        outb_bytes(long, 2)
    assert outb_bytes(long, 4)[2:4] == np.int16(14).tobytes()


# -- damage-equivalent loads against hand calculations ---------------------------------------
@pytest.mark.parametrize("m", [3.0, 4.0, 10.0])
def test_del_of_a_sine_is_its_range_times_frequency_to_the_one_over_m(m):
    # A cos(2 pi f t), f = 0.25 Hz, sampled at 100 Hz over 5 periods (crests and troughs sampled):
    # 5 cycles of range 2A in T = 20 s -> DEL = (5 (2A)^m / 20)^(1/m) = 2A f^(1/m)
    amplitude, f = 3.0, 0.25
    t = np.arange(0, 2001) * 0.01
    x = amplitude * np.cos(2 * np.pi * f * t)
    assert damage_equivalent_load(x, t[-1] - t[0], m) == pytest.approx(2 * amplitude * f ** (1 / m), rel=1e-9)


@pytest.mark.parametrize("m", [3.0, 4.0, 10.0])
def test_del_of_a_sine_plus_a_slower_sine_against_a_hand_rainflow_count(m):
    # x = cos(2 pi t) + 2 cos(2 pi t / 4) sampled at 2 Hz on the fast wave's crests and troughs:
    # x_n = (-1)^n + 2 cos(n pi / 4); one 4 s period: 3, sqrt2-1, 1, -1-sqrt2, -1, -1-sqrt2, 1, sqrt2-1.
    # ASTM E1049-85 rainflow by hand, per period: one cycle of range 4 + sqrt2 (max - min),
    # two of 1 - (sqrt2 - 1) = 2 - sqrt2 (around the upper crest), one of sqrt2 (the lower one).
    periods = 3
    n = np.arange(8 * periods + 1)
    x = (-1.0) ** n + 2 * np.cos(n * np.pi / 4)
    duration = 4.0 * periods
    damage = periods * ((4 + math.sqrt(2)) ** m + 2 * (2 - math.sqrt(2)) ** m + math.sqrt(2) ** m)
    hand = (damage / duration) ** (1 / m)
    assert damage_equivalent_load(x, duration, m) == pytest.approx(hand, rel=1e-12)


def test_channel_stats_window_table_and_json_rounding():
    t = np.arange(0, 2001) * 0.01
    data = synthetic({"TTDspFA": 0.5 + 0.1 * np.cos(2 * np.pi * 0.25 * t), "Azimuth": (36.0 * t) % 360})
    stats = channel_stats(data)
    tower = stats["TTDspFA"]
    assert tower["m"] == 4 and tower["unit"] == "m"
    assert tower["mean"] == pytest.approx(0.5, abs=1e-4) and tower["max"] == pytest.approx(0.6)
    assert tower["std"] == pytest.approx(0.1 / math.sqrt(2), rel=1e-3)
    assert tower["del"] == pytest.approx(0.2 * 0.25 ** 0.25, rel=1e-9)
    assert stats["Azimuth"]["del"] is None and stats["Azimuth"]["m"] is None
    later = channel_stats(data, start_s=10.0)
    assert later["TTDspFA"]["del"] == pytest.approx(0.2 * 0.25 ** 0.25, rel=1e-9)  # 10 s: 2.5 cycles
    only = channel_stats(data, channels=["Azimuth"])
    assert list(only) == ["Azimuth"]
    text = format_stats(stats, "run")
    assert "TTDspFA    m" in text and text.splitlines()[0] == "run"
    assert rounded({"a": {"x": 4999.9998399999995, "y": 1.23456789e-4, "m": None}}) == \
        {"a": {"x": 5000.0, "y": 1.23457e-4, "m": None}}
    with pytest.raises(InputError, match="--start"):
        channel_stats(data, start_s=20.0)


def test_welch_psd_integrates_to_the_variance():
    from windtwin.cosim.plots import welch_psd

    t = np.arange(0, 6000) * 0.01
    x = 2.0 * np.sin(2 * np.pi * 1.5 * t) + 7.0
    f, p = welch_psd(t, x)
    assert f[np.argmax(p)] == pytest.approx(1.5, abs=f[1])
    assert np.sum(p) * f[1] == pytest.approx(2.0**2 / 2, rel=0.02)  # Parseval: A^2 / 2
