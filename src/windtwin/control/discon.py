"""Call a compiled Bladed-style DISCON controller (ROSCO's libdiscon.so) through ctypes.

The Bladed external-controller interface (GH Bladed User Manual, Appendix A; used by
OpenFAST ServoDyn and ROSCO): one C entry point

    void DISCON(float *avrSWAP, int *aviFAIL, char *accINFILE, char *avcOUTNAME, char *avcMSG)

exchanging everything through the float32 "swap" array avrSWAP (records numbered from 1).
The records this adapter writes, as ROSCO's ReadAvrSWAP (rosco/controller/src/
ReadSetParameters.f90) reads them: 1 status (0 first call, 1 running, -1 last call),
2 time (s), 3 communication interval (s), 4 / 33 / 34 blade pitch (rad), 10 pitch actuator
type (0 = position), 14 shaft power (W), 15 electrical power (W), 20 generator speed (rad/s),
21 rotor speed (rad/s), 23 measured generator torque (N m), 24 yaw error (rad), 27 hub wind
speed (m/s), 28 pitch control type (0 collective), 49 message buffer length, 50 length of
accINFILE, 51 length of avcOUTNAME, 60 azimuth (rad), 61 number of blades, 129 size of the
array. Records read back: 45 collective pitch demand (rad), 47 generator torque demand (N m).
In the twin the controller unit gives the hub wind speed (27) from the wind node and the
azimuth (60) from the drivetrain's rotor angle (the wiring table), as ServoDyn passes
InflowWind's hub-height speed and ElastoDyn's azimuth. ROSCO's ReadAvrSWAP also reads 30-32
(blade root out-of-plane moments, used by its IPC), 53 and 83 (tower-top fore-aft
accelerations, used by its floating feedback and tower damper); the twin has no such outputs
yet, so they stay 0, and the NREL-5MW DISCON.IN turns those modes off (IPC_ControlMode,
Fl_Mode, TD_Mode 0). Record 27 matters: with 0 there (main before issue 10) the twin's rotor
fell from 9.15 to 4.6 rpm at 8 m/s within 10 s; with the hub wind it stays at 9.12-9.18 rpm
(OpenFAST + ROSCO from the same start: 8.85-9.40 rpm; tests/test_control_discon.py).

A DISCON library keeps its state in static (SAVEd) variables and ROSCO refuses a second
initialisation in one loaded image, so each DisconController loads its own copy of the
library (copied to a temporary directory). ROSCO's debug output (LoggingLevel > 0) goes
next to `avcOUTNAME`, which points into that directory too.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np

from windtwin.errors import InputError, SimulationError

SWAP_SIZE = 3000          # ROSCO's extended interface uses records above 1000
MESSAGE_SIZE = 1024


def _preload_dependencies(lib: Path) -> None:
    """Load the libraries a wheel bundles next to the package (auditwheel's `<pkg>.libs`,
    found through the RPATH $ORIGIN/../../<pkg>.libs) so that a copy of `lib` elsewhere still
    resolves them by soname."""
    bundled = lib.parent.parent.parent / f"{lib.parent.parent.name}.libs"
    if not bundled.is_dir():
        return
    pending = sorted(bundled.glob("*.so*"))
    for _ in range(len(pending)):
        failed = []
        for dep in pending:
            try:
                ctypes.CDLL(str(dep), mode=ctypes.RTLD_GLOBAL)
            except OSError:
                failed.append(dep)
        if not failed:
            return
        pending = failed


def rosco_library() -> Path | None:
    """Path of the libdiscon.so shipped by the installed rosco package (not imported)."""
    spec = importlib.util.find_spec("rosco")
    if spec is None or not spec.submodule_search_locations:
        return None
    for location in spec.submodule_search_locations:
        candidate = Path(location) / "lib" / "libdiscon.so"
        if candidate.exists():
            return candidate
    return None


def rosco_nrel5mw_discon_in() -> Path | None:
    """The NREL-5MW DISCON.IN shipped with the rosco package's examples, if installed."""
    spec = importlib.util.find_spec("rosco")
    if spec is None or not spec.submodule_search_locations:
        return None
    site = Path(next(iter(spec.submodule_search_locations))).parent
    candidate = site / "Examples" / "Test_Cases" / "NREL-5MW" / "DISCON.IN"
    return candidate if candidate.exists() else None


class DisconController:
    """A DISCON library as a controller with the BaselineController call shape."""

    is_static = False
    reads_measurements = True    # the controller unit passes wind_speed (record 27) and azimuth (60)

    def __init__(self, lib_path: str | Path | None = None,
                 discon_in_path: str | Path | None = None, *, gearbox_ratio: float = 97.0,
                 generator_efficiency: float = 0.944, n_blades: int = 3):
        lib = Path(lib_path) if lib_path is not None else rosco_library()
        if lib is None or not lib.is_file():
            raise InputError("lib_path", str(lib_path or "rosco/lib/libdiscon.so"),
                             "an existing DISCON shared library")
        infile = Path(discon_in_path) if discon_in_path is not None else rosco_nrel5mw_discon_in()
        if infile is None or not infile.is_file():
            raise InputError("discon_in_path", str(discon_in_path or "DISCON.IN"),
                             "an existing DISCON.IN controller input file")
        self.lib_path, self.discon_in_path = lib.resolve(), infile.resolve()
        self.gearbox_ratio = float(gearbox_ratio)
        self.generator_efficiency = float(generator_efficiency)
        self.n_blades = int(n_blades)
        self._workdir = tempfile.mkdtemp(prefix="windtwin-discon-")
        private = Path(self._workdir) / f"discon_{id(self):x}.so"
        shutil.copyfile(self.lib_path, private)
        try:
            _preload_dependencies(self.lib_path)
            self._lib = ctypes.CDLL(str(private))
            self._entry = self._lib.DISCON
        except (OSError, AttributeError) as exc:
            raise InputError("lib_path", str(self.lib_path),
                             f"a loadable library exporting DISCON ({exc})") from None
        self._entry.restype = None
        self._entry.argtypes = [ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_int),
                                ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p]
        self._swap = (ctypes.c_float * SWAP_SIZE)()
        self._fail = ctypes.c_int(0)
        self._infile = ctypes.create_string_buffer(str(self.discon_in_path).encode() + b"\0")
        self._outname = ctypes.create_string_buffer(
            str(Path(self._workdir) / "windtwin").encode() + b"\0")
        self._message = ctypes.create_string_buffer(MESSAGE_SIZE)
        self.calls = 0
        self.pitch = 0.0
        self.torque = 0.0
        self.pitch_rate = 0.0
        self.filtered_speed = 0.0
        self.finished = False

    def initialize(self, generator_speed: float, pitch: float, torque: float,
                   t: float = 0.0) -> None:
        """Set the pitch and torque the first call reports as measured (a trimmed start)."""
        self.pitch, self.torque = float(pitch), float(torque)
        self.filtered_speed = float(generator_speed)

    def electrical_power(self, generator_torque: float, generator_speed: float) -> float:
        """P_e = eta T_g omega_g (W)."""
        return self.generator_efficiency * float(generator_torque) * float(generator_speed)

    def _call(self, status: int, t: float) -> None:
        s = self._swap
        s[0] = float(status)
        s[48] = float(MESSAGE_SIZE)
        s[49] = float(len(self._infile.value) + 1)
        s[50] = float(len(self._outname.value) + 1)
        s[128] = float(SWAP_SIZE)
        self._fail.value = 0
        self._entry(s, ctypes.byref(self._fail), self._infile, self._outname, self._message)
        if self._fail.value < 0:
            detail = self._message.value.decode(errors="replace").strip()
            if self.calls == 0:
                raise InputError("discon_in_path", str(self.discon_in_path),
                                 f"a controller input {self.lib_path.name} accepts ({detail})")
            raise SimulationError("controller", "DISCON", int(round(t * 1e9)),
                                  f"{self.lib_path.name} failed: {detail}")

    def step(self, t: float, h: float, generator_speed: float, *, wind_speed: float = 0.0,
             measured_pitch: float | None = None, rotor_speed: float | None = None,
             azimuth: float = 0.0) -> tuple[float, float]:
        """One controller call (see BaselineController.step); the library's own filters act
        on the measured generator speed. Returns (pitch rad, generator torque N m)."""
        if self.finished:
            raise SimulationError("controller", "DISCON", int(round(t * 1e9)),
                                  "called after finish()")
        for name, value in (("t", t), ("h", h), ("generator_speed", generator_speed),
                            ("wind_speed", wind_speed)):
            if not math.isfinite(float(value)):
                raise InputError(name, value, "a finite number")
        if h <= 0.0:
            raise InputError("h", h, "a sample interval > 0 s")
        s = self._swap
        pitch = self.pitch if measured_pitch is None else float(measured_pitch)
        omega_g = float(generator_speed)
        omega_r = omega_g / self.gearbox_ratio if rotor_speed is None else float(rotor_speed)
        s[1], s[2] = float(t), float(h)
        s[3] = s[32] = s[33] = pitch
        s[9] = 0.0                                   # pitch position actuator
        s[13] = self.torque * omega_g                # shaft power at the generator
        s[14] = self.electrical_power(self.torque, omega_g)
        s[19], s[20] = omega_g, omega_r
        s[22] = self.torque
        s[23] = 0.0                                  # yaw error
        s[26] = float(wind_speed)
        s[27] = 0.0                                  # collective pitch
        s[59], s[60] = float(azimuth), float(self.n_blades)
        self._call(0 if self.calls == 0 else 1, t)
        self.calls += 1
        new_pitch, new_torque = float(s[44]), float(s[46])
        self.pitch_rate = (new_pitch - self.pitch) / h
        self.pitch, self.torque = new_pitch, new_torque
        self.filtered_speed = omega_g
        return self.pitch, self.torque

    def finish(self, t: float = 0.0) -> None:
        """Last call (status -1) so the library closes its files."""
        if self.calls and not self.finished:
            self._swap[1] = float(t)
            self._call(-1, t)
        self.finished = True

    def swap(self) -> np.ndarray:
        """A copy of the swap array (record i at index i - 1)."""
        return np.frombuffer(self._swap, dtype=np.float32).copy()

    def __del__(self):
        shutil.rmtree(getattr(self, "_workdir", ""), ignore_errors=True)
