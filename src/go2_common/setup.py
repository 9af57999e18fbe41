from setuptools import find_packages, setup

PACKAGE = "go2_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["model/*.xml", "model/*.urdf"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Go2 decoupled locomotion maintainers",
    maintainer_email="maintainers@go2-decoupled.dev",
    description="ROS-free core of the Go2 decoupled locomotion stack.",
    license="BSD-3-Clause",
)
