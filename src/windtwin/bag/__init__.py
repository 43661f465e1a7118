"""rosbag2-compatible recording without ROS: deterministic CDR, ros2msg schemas, MCAP files.

- `windtwin.bag.msgdefs`: find and parse installed `.msg` files, rosbag2 schema text, RIHS01
  type hashes (read from the `.json` descriptions, or computed).
- `windtwin.bag.cdr`: `encode(type_name, dict) -> bytes` and `decode(type_name, bytes) -> dict`
  with zeroed padding, so payloads are byte-identical between runs.
- `windtwin.bag.writer.BagWriter`: rosbag2-style MCAP writer (profile ros2, zstd chunks,
  indexes, statistics, QoS and type-hash channel metadata), crash-tolerant chunking.
- `windtwin.bag.reader`: checked reading (`read_messages`, `bag_info`, `payload_digest`).
- `windtwin.bag.recovery.repair`: rewrite an unfinished (killed) recording as a finished file.
- `windtwin.bag.playback`: the ROS-free part of replay (timing, topic selection).
- `windtwin.bag.commands`: the offline `bag-info`, `bag-repair`, `bag-digest` sub-commands.

Nothing here imports rclpy.
"""

import importlib

# name -> submodule; imported on first use, so that a node process that only encodes CDR
# does not load the MCAP writer, reader and zstd (a third of a second of start-up)
_EXPORTS = {
    "decode": "cdr", "encode": "cdr",
    "MessageTypeNotFound": "msgdefs", "get_msgdef": "msgdefs", "schema_text": "msgdefs", "type_hash": "msgdefs",
    "BagInfo": "reader", "BagMessage": "reader", "bag_info": "reader", "open_bag": "reader",
    "payload_digest": "reader", "read_messages": "reader",
    "RepairReport": "recovery", "repair": "recovery",
    "BagWriter": "writer", "QosProfile": "writer",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"windtwin.bag.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'windtwin.bag' has no attribute {name!r}")
