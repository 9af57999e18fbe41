from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sim_bridge_node"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Go2 decoupled locomotion maintainers",
    maintainer_email="maintainers@go2-decoupled.dev",
    description="MuJoCo hardware-in-the-loop bridge emulating the Go2 low-level motor interface (/lowcmd -> /lowstate).",
    license="BSD-3-Clause",
    entry_points={"console_scripts": [
        f"{PACKAGE} = {PACKAGE}.node:main",
        f"lowcmd_responder = {PACKAGE}.responder:main",
    ]},
)
