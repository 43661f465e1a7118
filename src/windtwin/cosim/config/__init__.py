"""Run configuration: one YAML file describes a twin run; the defaults live here, once.

`load_config(source)` is the only way in: a YAML path, a mapping, None (the embedded
default) or a `RunConfig`, laid over the defaults and checked key by key, then the command
line's overrides (`duration_s`, `namespace`, `turbines`). The result is a frozen `RunConfig`
read by attribute (`config.wind.type`, `config.outputs.bag`). An unknown or misspelt key, a
value of the wrong type or out of range raises `InputError` naming the dotted key, the value,
what was expected and the file, before anything runs. Relative paths in a file (`turbine`,
`wind.path`, `controller.library`, `controller.infile`, `outputs.bag`, `outputs.plots`)
resolve against the folder of that file. Units are SI and the key names carry them
(`rate_hz`, `duration_s`); angles that users type are in degrees only where the key says so
(`pitch_deg`).

fields.py: the section base, the checks, the namespace rule; sections.py: wind, controller,
aero, initial, outputs, structure; run.py: RunConfig (top-level keys, the farm) and the loader.
"""

from windtwin.cosim.config.fields import NS_PER_S, Section, Source, ros_namespace, setting, step_ns_from_rate
from windtwin.cosim.config.run import RunConfig, load_config, merge
from windtwin.cosim.config.sections import (CONTROLLER_KEYS, AeroSection, ControllerSection, InitialSection,
                                            OutputsSection, StructureSection, WindSection)

__all__ = [
    "NS_PER_S", "Section", "Source", "ros_namespace", "setting", "step_ns_from_rate", "RunConfig",
    "load_config", "merge", "CONTROLLER_KEYS", "AeroSection", "ControllerSection", "InitialSection",
    "OutputsSection", "StructureSection", "WindSection",
]
