"""colcon shim: every piece of metadata lives in pyproject.toml (setup.cfg says why)."""

import sys
from pathlib import Path

from setuptools import setup

# setuptools reads pyproject.toml from the working directory. Without it, setup() below would
# quietly build an empty trifinger_hrl 0.0.0, which is what `colcon build --symlink-install`
# gets: it runs `setup.py develop` in its build folder with only setup.py and setup.cfg
# linked there.
if not Path("pyproject.toml").is_file():
    sys.exit(
        "trifinger_hrl: run setup.py from the source folder (its metadata is in pyproject.toml); "
        "colcon build --symlink-install is not supported, use a plain colcon build"
    )

setup()
