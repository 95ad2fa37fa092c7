from setuptools import find_packages, setup

package_name = "dps_bag"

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
    maintainer="DPS suite maintainers",
    maintainer_email="dps-maintainers@example.com",
    description="rosbag2/MCAP bags of the DPS suite.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "reindex = dps_bag.cli:reindex_main",
            "baginfo = dps_bag.cli:baginfo_main",
        ],
    },
)
