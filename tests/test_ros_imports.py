"""What a ROS process of the twin imports: rosidl_generator_py without its code generator
(`windtwin_ros.__init__`)."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

CHILD = """
import sys
import windtwin_ros
from sensor_msgs.msg import JointState
JointState.__class__.__import_type_support__()
print("type support:", JointState.__class__._TYPE_SUPPORT is not None)
print("generator imported:", "rosidl_generator_py.generate_py_impl" in sys.modules)
import rosidl_generator_py.generate_py_impl
print("generator importable:", hasattr(rosidl_generator_py.generate_py_impl, "generate_py"))
"""


def test_a_twin_process_loads_message_type_supports_without_the_code_generator():
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True).stdout
    assert "generator imported: False" in out, out
    assert "type support: True" in out, out
    assert "generator importable: True" in out, out   # the halt is lifted: nothing else is kept from it
