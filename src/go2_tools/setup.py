from setuptools import setup

setup()  # declared in setup.cfg (ament_python reads both)
