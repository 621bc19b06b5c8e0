from setuptools import find_packages, setup

PACKAGE = "coord_arm_module"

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
    description="Per-arm module of Hsu's decentralized law (44), and independent resolved-acceleration mode (46).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "arm_module = coord_arm_module.arm_node:main",
        ],
    },
)
