import sys
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dps_control.laws import LAWS, node_name  # noqa: E402  (plain data, no numpy)

package_name = "dps_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="DPS suite maintainers",
    maintainer_email="dps-maintainers@example.com",
    description=("Robust adaptive fuzzy DP controller (RAFC), its baselines (fuzzy, MCF, AFC, "
                 "PID) and the waypoint/reference node."),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            *(f"{node_name(law)} = dps_control.control_node:main_{law}" for law in LAWS),
            "control_node = dps_control.control_node:main",
            "waypoint_node = dps_control.waypoint_node:main",
            "thrust_allocator = dps_control.allocator_node:main",
            "observer_node = dps_control.observer_node:main",
            "command_selector = dps_control.selector_node:main",
        ],
    },
)
