from setuptools import find_packages, setup

package_name = "hoop_core"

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
    maintainer="Hoop team",
    maintainer_email="dev@hoop-robotics.org",
    description=(
        "ROS-free core of the robotic hula-hoop: model, controllers, estimators, integration."
    ),
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "hoop-offline = hoop_core.offline:main",
            "hoop-sweep = hoop_core.sweep.cli:main",
        ],
    },
)
