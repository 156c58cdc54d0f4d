"""Maps the repository's top-level folders onto the one installed package.

``tetsprite/`` is the package itself (the command line, the root exception);
``kernels/``, ``sorter/``, ``renderer/`` and ``bench/`` become its subpackages
``tetsprite.kernels``, ``tetsprite.sorter``, ``tetsprite.renderer`` and
``tetsprite.bench``.  setuptools finds every package below each folder, so a
new subpackage cannot be left out of the wheel.  Everything else (metadata,
dependencies, package data) is in setup.cfg.
"""

from setuptools import find_packages, setup

FOLDERS = {
    "tetsprite": "tetsprite",
    "tetsprite.kernels": "kernels",
    "tetsprite.sorter": "sorter",
    "tetsprite.renderer": "renderer",
    "tetsprite.bench": "bench",
}


def packages():
    found = []
    for package, folder in FOLDERS.items():
        found.append(package)
        found += [f"{package}.{sub}" for sub in find_packages(folder)]
    return found


setup(packages=packages(), package_dir=FOLDERS)
