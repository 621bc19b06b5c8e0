from setuptools import find_packages, setup

PACKAGE = "coord_common"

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
    description="Shared ROS-free core: SE(3), scenario schema, models and laws, distribution, trajectories.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
