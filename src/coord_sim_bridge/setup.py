from setuptools import find_packages, setup

PACKAGE = "coord_sim_bridge"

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
    description="PyBullet stand-in for the hardware of a multi-arm cell, behind ros2_control's topics.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_bridge = coord_sim_bridge.bridge_node:main",
        ],
    },
)
