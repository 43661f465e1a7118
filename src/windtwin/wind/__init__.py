"""Wind inputs: steady, step, ramp, IEC 61400-1 gusts, Kaimal turbulence, files, TurbSim fields.

Every rotor-effective input is a `WindInput`: deterministic `speed(t)` / `speeds(t)` in m/s
and `direction(t)` / `directions(t)` in rad, uniform over the rotor (the seed paper's
assumption). `from_config(mapping, hub_height, rotor_diameter)` builds one from a run file's
`wind:` block. The wind over the rotor is a `WindField`: `velocity(t, points)` (m/s) at points
of the ground frame (x downwind, y left, z up from the tower base; see `windtwin.wind.field`),
built by `field_from_config`; `tower_potential_flow` adds the tower's influence. See
docs/wind.md for the models, their sources and the measured figures.
"""

from windtwin.wind.base import Ramp, Steady, Step, WindInput
from windtwin.wind.bts import BtsFile, decode_bts, encode_bts, read_bts, write_bts
from windtwin.wind.config import field_from_config, from_config
from windtwin.wind.field import (RotorAverage, UniformField, UniformWindFileField, WindField,
                                 disc_quadrature)
from windtwin.wind.files import FileWind, read_csv, read_hh, read_hh_columns
from windtwin.wind.full_field import FullField
from windtwin.wind.iec import (I_REF, V_REF, ExtremeCoherentGustDirectionChange,
                               ExtremeDirectionChange, ExtremeOperatingGust, ExtremeWindShear,
                               IECSite)
from windtwin.wind.tower import tower_offsets, tower_potential_flow
from windtwin.wind.turbulence import (KaimalTurbulence, extreme_turbulence, kaimal_psd,
                                      normal_turbulence)

__all__ = [
    "WindInput", "Steady", "Step", "Ramp", "IECSite", "V_REF", "I_REF",
    "ExtremeOperatingGust", "ExtremeCoherentGustDirectionChange", "ExtremeDirectionChange",
    "ExtremeWindShear", "KaimalTurbulence", "kaimal_psd", "normal_turbulence",
    "extreme_turbulence", "FileWind", "read_csv", "read_hh", "read_hh_columns", "from_config",
    "field_from_config", "WindField", "UniformField", "UniformWindFileField", "RotorAverage",
    "disc_quadrature", "FullField", "BtsFile", "read_bts", "decode_bts", "encode_bts",
    "write_bts", "tower_offsets", "tower_potential_flow",
]
