from glob import glob

from setuptools import find_packages, setup

package_name = "dps_tools"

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
    description="The ROS programs of the DPS suite: recorder, replay, run_case, composed, "
                "the live view (foxglove_node) and foxglove_bag.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder_node = dps_tools.recorder_node:main",
            "replay = dps_tools.replay:main",
            "run_case = dps_tools.run_case:main",
            "composed = dps_tools.composed:main",
            "foxglove_node = dps_tools.foxglove_node:main",
            "foxglove_bag = dps_tools.foxglove_bag:main",
        ],
    },
)
