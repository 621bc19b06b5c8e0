from setuptools import find_packages, setup

PACKAGE = "coord_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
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
        ],
    },
)
