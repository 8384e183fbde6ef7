"""Build of the ROS 2 package: its metadata is in setup.cfg."""

from setuptools import setup

setup()
