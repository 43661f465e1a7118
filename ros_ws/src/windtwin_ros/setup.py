from setuptools import find_packages, setup

package_name = "windtwin_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="windtwin developers",
    maintainer_email="windtwin@example.org",
    description="ROS 2 nodes of the windtwin wind turbine digital twin",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "windtwin_wind = windtwin_ros.wind:main",
            "windtwin_controller = windtwin_ros.controller:main",
            "windtwin_aero = windtwin_ros.aero:main",
            "windtwin_rotor = windtwin_ros.rotor:main",
            "windtwin_drivetrain = windtwin_ros.drivetrain:main",
            "windtwin_tower = windtwin_ros.tower:main",
            "windtwin_node = windtwin_ros.node:main",
            "windtwin_record = windtwin_ros.recorder:main",
            "windtwin_replay = windtwin_ros.replay:main",
            "windtwin_monitor = windtwin_ros.monitor:main",
            "windtwin_foxglove = windtwin_ros.foxglove_bridge:main",
            "windtwin_view = windtwin_ros.view:main",
        ],
    },
)
