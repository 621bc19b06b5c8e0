import glob
import os

from setuptools import find_packages, setup

PACKAGE = "coord_bringup"
# The repository's config/ (scenarios, robot registry, URDFs), installed as
# share/coord_bringup/config/ and found through the ament index (coord_ros.config_files).
# Globbed: a new scenario or robot needs no edit here.
HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.relpath(os.path.join(HERE, "..", "..", "config"), os.getcwd())


def config_files():
    out = []
    for sub in ("scenarios", "robots"):
        files = sorted(
            f
            for pattern in ("*.yaml", "*.urdf", "*.xacro", "*.stl", "*.dae", "*.obj")
            for f in glob.glob(os.path.join(CONFIG, sub, "**", pattern), recursive=True)
        )
        by_dir = {}
        for f in files:
            rel = os.path.relpath(os.path.dirname(f), CONFIG)
            by_dir.setdefault(os.path.join("share", PACKAGE, "config", rel), []).append(f)
        out += sorted(by_dir.items())
    return out


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        *config_files(),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Runners of a scenario: the node graph, the synchronous direct runner, the sequencer.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "graph = coord_bringup.graph:main",
            "direct_run = coord_bringup.direct_run:main",
            "sequencer = coord_bringup.sequencer_node:main",
            "compose = coord_bringup.compose:main",
        ],
    },
)
