"""ROS 2 adapters around windtwin core subsystems.

Importing the package first loads `rosidl_generator_py` without its code generator. Every
message type's `__import_type_support__` imports that package, and its `__init__` also imports
`generate_py_impl` (lark and rosidl_parser, for generating message code at build time), which a
running process never calls: 49 of its 62 ms here (Jazzy wheels, 2026-12-25), in every node, the
bring-up and each tool. The package `__init__` catches an ImportError from that one import, so
an entry of None in sys.modules makes it fail at once (Python's import system: a None in
sys.modules halts the import). The entry is removed right after, so a later
`import rosidl_generator_py.generate_py_impl` still works.
"""

import sys

_GENERATOR = "rosidl_generator_py.generate_py_impl"


def _without_code_generator() -> None:
    if "rosidl_generator_py" in sys.modules:
        return
    sys.modules[_GENERATOR] = None
    try:
        import rosidl_generator_py  # noqa: F401
    except ImportError:  # without ROS: the node modules say so themselves when imported
        pass
    finally:
        if sys.modules.get(_GENERATOR, 0) is None:
            del sys.modules[_GENERATOR]


_without_code_generator()
