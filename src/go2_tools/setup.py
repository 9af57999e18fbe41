from setuptools import find_packages, setup

PACKAGE = "go2_tools"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Go2 decoupled locomotion maintainers",
    maintainer_email="maintainers@go2-decoupled.dev",
    description="ros2 command line subset, rosbag2 recorder/reader (rosbags) and bag plots.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            # `ros2 run go2_tools plot_bag BAG` and `ros2 run go2_tools ros2cli topic list`
            "plot_bag = go2_tools.plot_bag:main",
            "ros2cli = go2_tools.ros2cli.main:main",
            # Stand-in for ros-jazzy-robot-state-publisher (go2_tools.robot_state_publisher).
            "robot_state_publisher = go2_tools.robot_state_publisher:main",
            # Stand-in for ros-jazzy-foxglove-bridge (go2_tools.foxglove_bridge).
            "foxglove_bridge = go2_tools.foxglove_bridge:main",
            # Stand-in for ros-jazzy-diagnostic-aggregator (go2_tools.diagnostic_aggregator).
            "diagnostic_aggregator = go2_tools.diagnostic_aggregator:main",
        ],
    },
)
