from setuptools import find_packages, setup

package_name = "hoop_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "mcap>=1.6", "PyYAML", "foxglove-sdk", "websockets"],
    zip_safe=True,
    maintainer="Hoop team",
    maintainer_email="dev@hoop-robotics.org",
    description="Bringup of the robotic hula-hoop: recorder node and rosbag2 MCAP bag tools.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "hoop_recorder = hoop_bringup.recorder:main",
            "hoop_foxglove = hoop_bringup.foxglove_bridge:main",
            "hoop-bag = hoop_bringup.bag.cli:main",
            "hoop-launch = hoop_bringup.launch:main",
            "hoop-report = hoop_bringup.report:main",
            "hoop-replay = hoop_bringup.replay:main",
            "hoop-regression = hoop_bringup.regression:main",
        ],
    },
)
