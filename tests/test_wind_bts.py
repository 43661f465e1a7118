"""TurbSim .bts files: the reader against hand-made files, hostile files, openfast_io as a peer,
and the full field's interpolation (Taylor's frozen turbulence, bilinear, tower) by hand."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from windtwin.errors import InputError
from windtwin.wind import (FullField, RotorAverage, WindField, decode_bts, encode_bts,
                           from_config, read_bts, write_bts)
from windtwin.wind.bts import HEADER

EXACT = ([1000.0] * 3, [0.0] * 3)  # slope 1000, offset 0: multiples of 1 mm/s are stored exactly
DT, DY, DZ, Z_BOTTOM, U_MEAN = 1.0, 10.0, 10.0, 80.0, 10.0


def small_grid(bump: float = 2.0) -> np.ndarray:
    """4 steps on a 3 x 3 grid (y = -10, 0, 10 m; z = 80, 90, 100 m):
    u = 8 + k + 0.1 j + 0.2 i (+ bump at step 1, centre node), v = 0.5 - 0.1 i, w = 0.01 k."""
    k, i, j = np.meshgrid(np.arange(4), np.arange(3), np.arange(3), indexing="ij")
    grid = np.empty((4, 3, 3, 3))
    grid[..., 0] = 8.0 + k + 0.1 * j + 0.2 * i
    grid[1, 1, 1, 0] += bump
    grid[..., 1] = 0.5 - 0.1 * i
    grid[..., 2] = 0.01 * k
    return grid


def small_tower() -> np.ndarray:
    """Two tower points (z = 80, 70 m): u = 6 - m + 0.5 k, v = w = 0."""
    k, m = np.meshgrid(np.arange(4), np.arange(2), indexing="ij")
    tower = np.zeros((4, 2, 3))
    tower[..., 0] = 6.0 - m + 0.5 * k
    return tower


def small_file(tmp_path, name="small.bts", tower=True, periodic=False, bump=2.0):
    path = tmp_path / name
    write_bts(path, small_grid(bump), dz=DZ, dy=DY, dt=DT, mean_speed=U_MEAN, hub_height=90.0,
              z_bottom=Z_BOTTOM, tower=small_tower() if tower else None, periodic=periodic,
              description="hand-made test field", scaling=EXACT)
    return path


def test_reader_gives_back_the_written_values_and_grid(tmp_path):
    bts = read_bts(small_file(tmp_path))
    assert (bts.nz, bts.ny, bts.n_tower, bts.n_steps) == (3, 3, 2, 4)
    assert not bts.periodic and bts.description == "hand-made test field"
    assert (bts.dt, bts.mean_speed, bts.hub_height, bts.z_bottom) == (1.0, 10.0, 90.0, 80.0)
    np.testing.assert_array_equal(bts.y, [-10.0, 0.0, 10.0])
    np.testing.assert_array_equal(bts.z, [80.0, 90.0, 100.0])
    np.testing.assert_array_equal(bts.tower_z, [80.0, 70.0])
    np.testing.assert_allclose(bts.grid_velocity(), small_grid(), atol=1e-12)
    np.testing.assert_allclose(bts.tower_velocity(), small_tower(), atol=1e-12)
    assert bts.grid_counts[1, 1, 1, 0] == 11300      # (8 + 1 + 0.1 + 0.2 + 2) * 1000


def test_turbsim_scaling_spans_the_int16_range():
    grid = small_grid()
    bts = decode_bts(encode_bts(grid, dz=DZ, dy=DY, dt=DT, mean_speed=U_MEAN, hub_height=90.0,
                                z_bottom=Z_BOTTOM))
    counts = bts.grid_counts[..., 0]
    assert counts.min() == -32768 and counts.max() == 32767
    span = grid[..., 0].max() - grid[..., 0].min()                 # 5.5 m/s over 65535 steps
    np.testing.assert_allclose(bts.grid_velocity(), grid, atol=0.5 * span / 65535 * 1.01)
    # a constant component (w = 0 here) is stored with slope 1 and comes back exactly
    flat = encode_bts(np.zeros((2, 2, 2, 3)) + 3.25, dz=1, dy=1, dt=1, mean_speed=3.25,
                      hub_height=1.5, z_bottom=1.0)
    assert np.all(decode_bts(flat).grid_velocity() == 3.25)


# ---------------------------------------------------------------------------------------------
# hostile and truncated files: one InputError line naming the field


def _good_bytes() -> bytes:
    return encode_bts(small_grid(), dz=DZ, dy=DY, dt=DT, mean_speed=U_MEAN, hub_height=90.0,
                      z_bottom=Z_BOTTOM, tower=small_tower(), scaling=EXACT)


def _with(field: str, value) -> bytes:
    data = bytearray(_good_bytes())
    offset = 0
    for name, code in HEADER:
        if name == field:
            struct.pack_into(code, data, offset, value)
            return bytes(data)
        offset += struct.calcsize(code)
    raise KeyError(field)


def _error(data: bytes) -> InputError:
    with pytest.raises(InputError) as caught:
        decode_bts(data, "hostile.bts")
    message = str(caught.value)
    assert "\n" not in message and message.startswith("hostile.bts: bts.")
    return caught.value


@pytest.mark.parametrize("cut, field", [(0, "id"), (1, "id"), (2, "nz"), (9, "ny"),
                                        (17, "n_steps"), (29, "dt"), (30, "u_hub"), (45, "slope_u"),
                                        (69, "n_char")])
def test_truncated_header_names_the_field(cut, field):
    assert _error(_good_bytes()[:cut]).field == f"bts.{field}"


@pytest.mark.parametrize("field, value", [
    ("id", 9), ("nz", 1), ("ny", -3), ("n_tower", -1), ("n_steps", 1), ("n_char", -5),
    ("dz", 0.0), ("dy", -1.0), ("dt", float("nan")), ("u_hub", 0.0), ("z_bottom", -5.0),
    ("z_hub", float("inf")), ("slope_v", 0.0), ("offset_w", float("nan")),
    ("n_tower", 10)])                     # tower points 80 .. -10 m: below the ground
def test_bad_header_values_name_the_field(field, value):
    error = _error(_with(field, value))
    assert error.field == f"bts.{field}"


def test_sizes_that_do_not_match_the_data():
    assert _error(_good_bytes()[:-1]).field == "bts.data"            # truncated by one byte
    assert _error(_good_bytes() + b"\0\0").field == "bts.data"       # more than announced
    huge = _with("n_steps", 2**31 - 1)                               # would need ~ 250 GB
    assert "truncated" in str(_error(huge))
    assert _error(_with("n_char", 10**6)).field == "bts.n_char"       # beyond the file
    assert _error(_with("nz", 40000)).field == "bts.data"


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(InputError, match="wind.path"):
        read_bts(tmp_path / "none.bts")


# ---------------------------------------------------------------------------------------------
# openfast_io's TurbSimFile (OpenFAST's own Python reader/writer) as an independent peer


def test_openfast_io_reads_what_we_write_and_we_read_what_it_writes(tmp_path):
    turbsim = pytest.importorskip("openfast_io.turbsim_file")
    rng = np.random.default_rng(7)
    grid = 9.0 + rng.normal(0.0, 1.5, size=(6, 4, 5, 3))             # (t, z, y, component)
    tower = 7.0 + rng.normal(0.0, 1.0, size=(6, 3, 3))
    ours = tmp_path / "ours.bts"
    write_bts(ours, grid, dz=8.0, dy=6.0, dt=0.25, mean_speed=9.0, hub_height=90.0,
              z_bottom=78.0, tower=tower)
    peer = turbsim.TurbSimFile(str(ours))
    np.testing.assert_allclose(peer["u"], np.transpose(grid, (3, 0, 2, 1)), atol=1e-4)
    np.testing.assert_allclose(peer["uTwr"], np.transpose(tower, (2, 0, 1)), atol=1e-4)
    np.testing.assert_allclose(peer["z"], read_bts(ours).z)
    np.testing.assert_allclose(peer["y"], read_bts(ours).y)
    np.testing.assert_allclose(peer["zTwr"], read_bts(ours).tower_z)

    theirs = tmp_path / "theirs.bts"
    peer.write(str(theirs))                                          # their scaling, their ID
    back = read_bts(theirs)
    again = turbsim.TurbSimFile(str(theirs))
    np.testing.assert_allclose(np.transpose(back.grid_velocity(), (3, 0, 2, 1)), again["u"],
                               rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(np.transpose(back.tower_velocity(), (2, 0, 1)), again["uTwr"],
                               rtol=1e-6, atol=1e-5)
    assert back.dt == pytest.approx(0.25) and back.mean_speed == pytest.approx(again["uRef"])


# ---------------------------------------------------------------------------------------------
# the full field: Taylor's frozen turbulence, bilinear in y-z, linear in time, tower


def test_interpolation_by_hand(tmp_path):
    field = FullField.from_file(str(small_file(tmp_path)))
    # x_0 = half the grid width = 10 m; at x = 0, t = 0.5 s: tau = 0.5 + 10/10 = 1.5 s
    # (steps 1 and 2, half each); y = 5: between j = 1 and 2 (half); z = 85: i = 0 and 1.
    # linear part: 8 + 1.5 + 0.1*1.5 + 0.2*0.5 = 9.75; the bump 2 at step 1, node (1, 1),
    # has weight 0.5 (time) * 0.5 (y) * 0.5 (z) = 0.125: u = 9.75 + 0.25 = 10.0
    # v = 0.5 - 0.1*0.5 = 0.45, w = 0.01*1.5 = 0.015
    v = field.velocity(0.5, [0.0, 5.0, 85.0])
    np.testing.assert_allclose(v, [10.0, 0.45, 0.015], atol=1e-12)
    # frozen turbulence: 5 m upwind the same air arrives 0.5 s later at x = 0
    np.testing.assert_allclose(field.velocity(0.0, [-5.0, 5.0, 85.0]), v, atol=1e-12)
    # vectorized over any shape of points
    pts = np.array([[[0.0, 5.0, 85.0], [0.0, -10.0, 100.0]]] * 3)     # (3, 2, 3)
    out = field.velocity(0.5, pts)
    assert out.shape == (3, 2, 3)
    np.testing.assert_allclose(out[:, 0], np.tile(v, (3, 1)), atol=1e-12)
    # corner node (i = 2, j = 0) at tau 1.5: 8 + 1.5 + 0 + 0.4 = 9.9
    np.testing.assert_allclose(out[:, 1, 0], 9.9, atol=1e-12)


def test_tower_points_and_ground(tmp_path):
    field = FullField.from_file(str(small_file(tmp_path)))
    # at t = 0, x = 0: tau = 1 s (step 1); tower u = 6 - m + 0.5
    # z = 75 m is halfway between the tower points at 80 (6.5) and 70 (5.5) m; y is ignored
    np.testing.assert_allclose(field.velocity(0.0, [0.0, 3.0, 75.0]), [6.0, 0, 0], atol=1e-12)
    # below the lowest tower point (70 m, 5.5 m/s): linear to zero at the ground
    np.testing.assert_allclose(field.velocity(0.0, [0.0, 0.0, 35.0]), [2.75, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(field.velocity(0.0, [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), 0.0)


def test_points_outside_the_field_raise(tmp_path):
    field = FullField.from_file(str(small_file(tmp_path, tower=False)))
    for point, why in (([0.0, 10.5, 90.0], "beside or above"), ([0.0, 0.0, 100.5], "above"),
                       ([0.0, 0.0, 79.0], "no tower points")):
        with pytest.raises(InputError, match=why):
            field.velocity(0.0, point)
    field.velocity(0.0, [0.0, 10.0 + 0.005, 100.0 + 0.005])       # within 1e-3 cells
    # time: tau = t + 1 must stay within 0 .. 3 s at x = 0
    assert field.time_range(0.0) == (-1.0, 2.0)
    np.testing.assert_allclose(field.velocity(2.0, [0.0, 0.0, 90.0])[0], 8 + 3 + 0.1 + 0.2)
    with pytest.raises(InputError, match="long enough"):
        field.velocity(2.1, [0.0, 0.0, 90.0])
    with pytest.raises(InputError, match="long enough"):
        field.velocity(0.0, [11.0, 0.0, 90.0])                      # downwind of the start


def test_periodic_field_wraps_from_the_last_step_to_the_first(tmp_path):
    field = FullField.from_file(str(small_file(tmp_path, periodic=True, bump=0.0)))
    assert field.x_start == 0.0 and field.period == 4.0             # n_steps dt
    # hub node (i = 1, j = 1): u = 8 + k + 0.3; halfway from step 3 (11.3) to step 0 (8.3)
    for t in (3.5, -0.5, 7.5):
        assert field.velocity(t, [0.0, 0.0, 90.0])[0] == pytest.approx(9.8, abs=1e-12)
    assert field.velocity(4.25, [0.0, 0.0, 90.0])[0] == pytest.approx(8.55, abs=1e-12)


def test_disc_average_exact_and_equal_to_sampling_the_field(tmp_path):
    field = FullField.from_file(str(small_file(tmp_path)))
    times = np.array([-0.75, 0.0, 0.3, 1.9])
    centre, radius = np.array([0.0, 0.0, 90.0]), 9.5
    fast = field.disc_averages(times, centre, radius)
    sampled = WindField.disc_averages(field, times, centre, radius)   # quadrature over velocity
    np.testing.assert_allclose(fast, sampled, atol=1e-12)
    # without the bump the field is linear in y and z: the disc mean is the value at the hub
    flat = FullField.from_file(str(small_file(tmp_path, "flat.bts", bump=0.0)))
    tau = times + 1.0
    np.testing.assert_allclose(flat.disc_averages(times, centre, radius)[:, 0],
                               8.0 + tau + 0.1 + 0.2, atol=1e-12)
    with pytest.raises(InputError, match="rotor disc leaves the grid"):
        field.disc_average(0.0, centre, 10.5)


def test_rotor_average_drives_the_rotor_effective_input(tmp_path):
    small_file(tmp_path)
    wind = from_config({"type": "file", "format": "bts", "path": "small.bts"}, hub_height=90.0,
                       rotor_diameter=19.0, base_dir=tmp_path)
    assert isinstance(wind, RotorAverage)
    mean = wind.field.disc_average(0.3, [0.0, 0.0, 90.0], 9.5)
    assert wind.speed(0.3) == pytest.approx(np.hypot(mean[0], mean[1]), abs=1e-12)
    assert wind.shaft_speed(0.3) == pytest.approx(mean[0], abs=1e-12)   # the downwind mean
    assert wind.direction(0.3) == pytest.approx(np.arctan2(-mean[1], mean[0]), abs=1e-12)
    with pytest.raises(InputError, match="rotor disc leaves the grid"):
        from_config({"type": "file", "path": str(tmp_path / "small.bts")}, 90.0, 30.0)


def test_a_bts_file_drives_the_twin(tmp_path):
    """The rotor-effective twin runs on the disc average of a TurbSim field (path relative to
    the run file), and its wind topic carries that average."""
    from windtwin.cosim.config import load_config
    from windtwin.cosim.runs import simulate

    steps, n = 12, 15                                    # 140 m square grid, 11 s of field
    rng = np.random.default_rng(3)
    grid = (np.array([9.0, 0.0, 0.0])
            + rng.normal(0.0, 0.8, size=(steps, n, n, 3)) * np.array([1.0, 0.5, 0.3]))
    write_bts(tmp_path / "turb.bts", grid, dz=10.0, dy=10.0, dt=1.0, mean_speed=10.0,
              hub_height=90.0, z_bottom=20.0)
    (tmp_path / "run.yaml").write_text(
        "duration_s: 0.5\nwind: {type: file, format: bts, path: turb.bts}\n"
        "outputs: {bag: null, plots: null}\n")
    config = load_config(tmp_path / "run.yaml")
    result, twin = simulate(config, None)
    assert result.stopped is None and result.steps == 50
    from windtwin.turbine import load

    turbine = load(config.turbine)
    wind = from_config(config.wind.to_dict(), turbine.hub_height, 2.0 * turbine.tip_radius)
    sampled = np.arange(1, 51) * twin.step_ns * 1e-9     # the wind unit's sample times
    np.testing.assert_array_equal(result.series("wind", "wind_speed")[-50:],
                                  wind.speeds(sampled))
    assert np.ptp(result.series("wind", "wind_speed")) > 0.01   # the field varies in time
