"""The `tower` node of the twin (console script `windtwin_tower`): `windtwin_ros.node.LockstepNode` running the tower subsystem."""

from typing import NoReturn

from windtwin_ros.node import main as _node_main


def main(args=None) -> NoReturn:
    _node_main(args, default_name="tower")


if __name__ == "__main__":
    main()
