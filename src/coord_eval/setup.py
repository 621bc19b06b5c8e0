from setuptools import find_packages, setup

PACKAGE = "coord_eval"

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
    description="Evaluation of a run against the simulator's own state: report, CSV, plots (from the run's rosbag2).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "evaluate = coord_eval.evaluate:main",
        ],
    },
)
