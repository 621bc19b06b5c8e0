from setuptools import find_packages, setup

PACKAGE = "coord_coordinator"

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
    description="Coordinator of Hsu's decentralized multi-arm law (40)-(43).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "coordinator = coord_coordinator.coordinator_node:main",
        ],
    },
)
