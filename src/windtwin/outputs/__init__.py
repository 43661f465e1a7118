"""A run's results as OpenFAST output channels: the channel table, file writers, statistics.

- `channels`: `CHANNELS`, the table of OpenFAST channel names, units, meanings and where each
  comes from in a windtwin bag; `read_channels(bag)` and `ChannelCollector` give a `ChannelData`.
- `writers`: `write_channels(path, channels, format)` for `.outb` (OpenFAST's binary), `.out`
  (OpenFAST's text) and `.csv`.
- `stats`: mean, std, min, max and the short-term damage-equivalent load of each channel.

The commands are `windtwin export`, `windtwin stats` and `windtwin plot` (docs/outputs.md).
"""

from windtwin.outputs.channels import CHANNELS, ChannelCollector, ChannelData, channel, read_channels
from windtwin.outputs.stats import channel_stats, damage_equivalent_load
from windtwin.outputs.writers import FORMATS, write_channels

__all__ = ["CHANNELS", "ChannelCollector", "ChannelData", "channel", "read_channels", "channel_stats",
           "damage_equivalent_load", "FORMATS", "write_channels"]
