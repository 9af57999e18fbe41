from glob import glob

from setuptools import find_packages, setup

PACKAGE = "policy_node"


def _policy_files():
    """(share dir, files) of each trained policy under policies/<method>/ (none before training)."""
    out = []
    for method_dir in sorted(glob("policies/*/")):
        files = sorted(glob(f"{method_dir}*.pt") + glob(f"{method_dir}*.md"))
        if files:
            out.append((f"share/{PACKAGE}/{method_dir.rstrip('/')}", files))
    return out


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        *_policy_files(),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Go2 decoupled locomotion maintainers",
    maintainer_email="maintainers@go2-decoupled.dev",
    description="RL motion-tracking policy of the Go2 (50 Hz inference node) and its MuJoCo PPO training code.",
    license="BSD-3-Clause",
    entry_points={"console_scripts": [f"{PACKAGE} = {PACKAGE}.node:main"]},
)
