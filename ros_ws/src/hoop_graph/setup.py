from glob import glob

from setuptools import find_packages, setup

package_name = "hoop_graph"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Hoop team",
    maintainer_email="dev@hoop-robotics.org",
    description="The hoop graph's shared parts: contract, conversions, parameters, node base.",
    license="BSD-3-Clause",
)
