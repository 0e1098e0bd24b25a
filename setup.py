"""Build script for the uvm_correction ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "uvm_correction"

NODES = {
    "nav_gyro_sim": "uvm_correction.nodes.nav_gyro_sim:main",
    "fps": "uvm_correction.nodes.fps:main",
    "cmt": "uvm_correction.nodes.cmt:main",
    "ipk": "uvm_correction.nodes.ipk:main",
    "arm_plant": "uvm_correction.nodes.arm_plant:main",
    "recorder": "uvm_correction.nodes.recorder:main",
    "replay": "uvm_correction.nodes.replay:main",
    "report": "uvm_correction.reporting.report:main",
    "viz": "uvm_correction.nodes.viz:main",
    "composed": "uvm_correction.nodes.composed:main",
}
TOOLS = {
    "offline_sim": "uvm_correction.tools.offline_sim:main",
    "envelope": "uvm_correction.tools.envelope:main",
    "bag_recover": "uvm_correction.bags.bag_recover:main",
    "bag_viz": "uvm_correction.bags.bag_viz:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.urdf") + glob("config/*.json")),
        (f"share/{PACKAGE}/config/sensors", glob("config/sensors/*.yaml")),
        (f"share/{PACKAGE}/config/arms", glob("config/arms/*.urdf")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uvm_correction maintainers",
    maintainer_email="maintainers@uvm-correction.invalid",
    description="Trajectory correction for a manipulator on a drifting underwater vehicle.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in {**NODES, **TOOLS}.items()],
    },
)
