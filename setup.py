"""For colcon, which recognises a Python package by a setup.py whose setup() call takes no
arguments; every piece of metadata is in setup.cfg."""

from setuptools import setup

setup()
