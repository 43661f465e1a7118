"""`windtwin bem`: JSON figures, the operating point options, plots and input errors."""

import json

import pytest

from windtwin.cli import main


def run(capsys, *argv):
    code = main(["bem", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_json_at_the_cp_peak(capsys):
    code, out, _ = run(capsys, "--preset", "nrel5mw", "--tsr", "7.5", "--pitch", "0", "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("cp", "ct", "cq", "aero_power_w", "thrust_n", "aero_torque_nm", "tsr", "converged"):
        assert key in data
    assert 0.46 <= data["cp"] <= 0.49 and data["converged"] is True
    assert data["tsr"] == pytest.approx(7.5)
    assert data["aero_power_w"] == pytest.approx(data["aero_torque_nm"] * data["rotor_speed_rad_s"])
    # Cp = P / (1/2 rho pi R^2 U^3) with R = 63 cos(2.5 deg), U = 8 m/s
    import math
    area = math.pi * (63.0 * math.cos(math.radians(2.5))) ** 2
    assert data["cp"] == pytest.approx(data["aero_power_w"] / (0.5 * 1.225 * area * 8.0 ** 3))


def test_rpm_and_pitch_in_degrees(capsys):
    _, out0, _ = run(capsys, "--rpm", "12.1", "--wind", "11.4", "--pitch", "0", "--json")
    _, out5, _ = run(capsys, "--rpm", "12.1", "--wind", "11.4", "--pitch", "5", "--json")
    d0, d5 = json.loads(out0), json.loads(out5)
    assert d0["rotor_speed_rpm"] == pytest.approx(12.1) and d5["pitch_deg"] == pytest.approx(5.0)
    assert d5["cp"] < d0["cp"]                  # 5 deg towards feather sheds power at rated
    assert 5.0e6 < d0["aero_power_w"] < 5.8e6        # about rated (5.3 MW mechanical, Jonkman 2009)


def test_turbine_file_and_plots(capsys, tmp_path):
    from windtwin.turbine import load, save
    path = tmp_path / "t.yaml"
    save(load("nrel5mw"), path)
    code, out, _ = run(capsys, "--file", str(path), "--tsr", "7.5", "--pitch", "0", "--json",
                       "--plot", str(tmp_path / "plots"))
    assert code == 0
    data = json.loads(out)
    assert 0.46 <= data["cp"] <= 0.49
    for name in ("cp_tsr.png", "induction.png", "loads.png"):
        png = tmp_path / "plots" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, field", [
    (["--tsr", "7", "--wind", "nan"], "--wind"),
    (["--tsr", "7", "--wind", "inf"], "--wind"),
    (["--tsr", "7", "--wind", "-2"], "--wind"),
    (["--tsr", "7", "--pitch", "95"], "--pitch"),
    (["--tsr", "-1"], "--tsr"),
    (["--rpm", "nan"], "--rpm"),
])
def test_bad_input_exits_2_naming_the_field(capsys, argv, field):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert field in err and "Traceback" not in err
